//! The per-vertex weight text format: one weight per line, in vertex order.
//!
//! Lines starting with `#` and blank lines are ignored, so a file can carry a header. This is what the
//! relief command writes (`weights.txt`) and what `--weights` reads.

use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;

/// Parses a weight file; `name` names it in messages.
pub fn decode_weights(text: &str, name: &str) -> Result<Vec<Real>> {
    let mut out = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let value: Real = line.parse().map_err(|_| {
            Error::new(
                ErrorKind::Parse,
                format!("{name}: line {}: `{line}` is not a number (one weight per line)", number + 1),
            )
        })?;
        if !value.is_finite() {
            return Err(Error::new(
                ErrorKind::Parse,
                format!("{name}: line {}: weight is not finite", number + 1),
            ));
        }
        out.push(value);
    }
    Ok(out)
}

/// Writes weights, one per line, after a comment header.
pub fn encode_weights(values: &[Real], header: &str) -> String {
    let mut s = String::with_capacity(values.len() * 10 + header.len() + 4);
    for line in header.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    for v in values {
        s.push_str(&format!("{v:.6}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let text = encode_weights(&[0.0, 0.25, 1.0], "motion weights\nof a test");
        assert_eq!(decode_weights(&text, "w").unwrap(), vec![0.0, 0.25, 1.0]);
        let err = decode_weights("0.1\nabc\n", "w.txt").unwrap_err().to_string();
        assert!(err.contains("w.txt: line 2"), "{err}");
    }
}
