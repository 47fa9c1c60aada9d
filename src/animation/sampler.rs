//! Keyframe samplers: step, linear (spherical for rotations) and cubic-spline interpolation of glTF 2.0
//! animation channels (glTF 2.0 specification, §3.11 and Appendix C).

use crate::math::Real;

/// How a sampler interpolates between its keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold each key's value until the next key.
    Step,
    /// Linear interpolation; rotations (unit quaternions) are interpolated spherically along the shorter arc.
    Linear,
    /// Cubic Hermite spline: each key carries an in-tangent, a value and an out-tangent.
    CubicSpline,
}

/// A sampler: key times and their values, `width` numbers per value.
///
/// For [`Interpolation::CubicSpline`] each key holds `3 × width` numbers: in-tangent, value, out-tangent.
/// [`Sampler::new`] checks the sizes and the times, so sampling never fails.
#[derive(Clone, Debug)]
pub struct Sampler {
    times: Vec<Real>,
    values: Vec<Real>,
    width: usize,
    interpolation: Interpolation,
}

impl Sampler {
    /// A sampler, or a message saying what is wrong: no keys, times not finite and strictly increasing,
    /// a value count that is not `keys × width` (× 3 for a cubic spline), a cubic spline of one key.
    pub fn new(
        times: Vec<Real>,
        values: Vec<Real>,
        width: usize,
        interpolation: Interpolation,
    ) -> Result<Sampler, String> {
        if times.is_empty() || width == 0 {
            return Err("the sampler has no keys".into());
        }
        if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err("the key times are not finite and strictly increasing".into());
        }
        let per_key = if interpolation == Interpolation::CubicSpline { 3 * width } else { width };
        if values.len() != times.len() * per_key {
            return Err(format!(
                "{} output values for {} keys of {} numbers{}",
                values.len(),
                times.len(),
                width,
                if per_key > width { " (in-tangent, value, out-tangent each)" } else { "" }
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err("an output value is not finite".into());
        }
        Ok(Sampler { times, values, width, interpolation })
    }

    /// The key times, in seconds.
    pub fn times(&self) -> &[Real] {
        &self.times
    }

    /// Numbers per value (3 for a translation, 4 for a rotation, the target count for morph weights).
    pub fn width(&self) -> usize {
        self.width
    }

    /// The value of key `k`.
    fn value(&self, k: usize) -> &[Real] {
        let w = self.width;
        match self.interpolation {
            Interpolation::CubicSpline => &self.values[(3 * k + 1) * w..(3 * k + 2) * w],
            _ => &self.values[k * w..(k + 1) * w],
        }
    }

    /// The value at time `t` (seconds) into `out` (`width` numbers). Outside the keys' range the first or
    /// last value holds. With `rotation`, values are unit quaternions (x, y, z, w): linear interpolation is a
    /// slerp along the shorter arc and a cubic spline's result is normalised.
    pub fn sample(&self, t: Real, rotation: bool, out: &mut [Real]) {
        let n = self.times.len();
        let k = self.times.partition_point(|&key| key <= t);
        if k == 0 || k == n {
            out.copy_from_slice(self.value(if k == 0 { 0 } else { n - 1 }));
            return;
        }
        let (k, t0, t1) = (k - 1, self.times[k - 1], self.times[k]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        match self.interpolation {
            Interpolation::Step => out.copy_from_slice(self.value(k)),
            Interpolation::Linear if rotation => slerp(self.value(k), self.value(k + 1), s, out),
            Interpolation::Linear => {
                for ((o, a), b) in out.iter_mut().zip(self.value(k)).zip(self.value(k + 1)) {
                    *o = a + s * (b - a);
                }
            }
            Interpolation::CubicSpline => {
                let w = self.width;
                let out_tangent = &self.values[(3 * k + 2) * w..(3 * k + 3) * w];
                let in_tangent = &self.values[3 * (k + 1) * w..(3 * (k + 1) + 1) * w];
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, dt * (s3 - 2.0 * s2 + s));
                let (h01, h11) = (-2.0 * s3 + 3.0 * s2, dt * (s3 - s2));
                for i in 0..w {
                    out[i] = h00 * self.value(k)[i]
                        + h10 * out_tangent[i]
                        + h01 * self.value(k + 1)[i]
                        + h11 * in_tangent[i];
                }
                if rotation {
                    normalise(out);
                }
            }
        }
    }
}

/// Spherical interpolation of unit quaternions along the shorter arc (the specification's formula); nearly
/// equal ones are interpolated linearly and normalised.
fn slerp(a: &[Real], b: &[Real], s: Real, out: &mut [Real]) {
    let dot: Real = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let sign = if dot < 0.0 { -1.0 } else { 1.0 };
    let angle = dot.abs().min(1.0).acos();
    let (wa, wb) = if angle.sin() < 1e-9 {
        (1.0 - s, s)
    } else {
        (((1.0 - s) * angle).sin() / angle.sin(), (s * angle).sin() / angle.sin())
    };
    for i in 0..a.len() {
        out[i] = wa * a[i] + sign * wb * b[i];
    }
    normalise(out);
}

fn normalise(q: &mut [Real]) {
    let norm = q.iter().map(|x| x * x).sum::<Real>().sqrt();
    if norm > 0.0 {
        q.iter_mut().for_each(|x| *x /= norm);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(s: &Sampler, t: Real, rotation: bool) -> Vec<Real> {
        let mut out = vec![0.0; s.width()];
        s.sample(t, rotation, &mut out);
        out
    }

    #[test]
    fn step_and_linear_and_clamping() {
        let step = Sampler::new(vec![0.0, 1.0], vec![1.0, 3.0], 1, Interpolation::Step).unwrap();
        assert_eq!(at(&step, 0.99, false), [1.0]);
        assert_eq!(at(&step, 1.0, false), [3.0]);
        let lin = Sampler::new(vec![1.0, 3.0], vec![1.0, 3.0], 1, Interpolation::Linear).unwrap();
        assert_eq!(at(&lin, 2.5, false), [2.5]);
        assert_eq!(at(&lin, -4.0, false), [1.0]);
        assert_eq!(at(&lin, 9.0, false), [3.0]);
    }

    #[test]
    fn slerp_takes_the_shorter_arc() {
        // 0° and 90° about Y, the second given with its sign flipped: halfway is 45° about Y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let values = vec![0.0, 0.0, 0.0, 1.0, 0.0, -h, 0.0, -h];
        let s = Sampler::new(vec![0.0, 1.0], values, 4, Interpolation::Linear).unwrap();
        let q = at(&s, 0.5, true);
        let half = (std::f64::consts::PI / 8.0).sin();
        assert!(
            (q[1] - half).abs() < 1e-12 && (q[3] - (std::f64::consts::PI / 8.0).cos()).abs() < 1e-12,
            "{q:?}"
        );
    }

    #[test]
    fn cubic_spline_is_hermite() {
        // Keys (t, v) = (0, 0) and (2, 1), out-tangent 1 at the first, in-tangent 0 at the second.
        let values = vec![9.0, 0.0, 1.0, 0.0, 1.0, 9.0];
        let s = Sampler::new(vec![0.0, 2.0], values, 1, Interpolation::CubicSpline).unwrap();
        // s = 0.5: h00 = 0.5, h10 = 2 × 0.125, h01 = 0.5, h11 = 2 × (−0.125).
        assert!((at(&s, 1.0, false)[0] - (0.25 + 0.5)).abs() < 1e-12);
        assert_eq!(at(&s, 2.0, false), [1.0]);
    }

    #[test]
    fn bad_samplers_are_refused() {
        assert!(Sampler::new(vec![], vec![], 1, Interpolation::Step).is_err());
        assert!(Sampler::new(vec![1.0, 1.0], vec![0.0, 0.0], 1, Interpolation::Step).is_err());
        assert!(Sampler::new(vec![0.0, 1.0], vec![0.0; 2], 1, Interpolation::CubicSpline).is_err());
        assert!(Sampler::new(vec![0.0], vec![0.0; 3], 1, Interpolation::CubicSpline).is_ok());
    }
}
