//! The worst sample of a triangle of a height field: the grid sample inside it farthest (vertically) from
//! the plane through its corners. This is the inner loop of the adaptive triangulation ([`super::tin`]),
//! so it runs in the widest vector lanes the processor has, and every version gives the same answer.
//!
//! Two walks, chosen by the triangle's width: narrow triangles (most of a fine triangulation's) walk the
//! rows of their bounding box, one or two vectors per row, with the three edge functions as lane masks, so
//! that no row needs bounds of its own and no loop depends on the row's length; wide triangles walk each
//! row between its two edges. Both read only samples inside the closed triangle (with a slack of 1e-9 for
//! corners that are not whole cells, so that no sample on an edge is lost to rounding), and both measure a
//! sample the same way: the plane's height `(q y + r) + p x`, one rounding per operation, never fused.
//! Among equal errors the first sample in row-major order wins, so the choice never depends on the lanes.

/// Narrow triangles: at most this many columns in their bounding box.
const NARROW_COLUMNS: usize = 16;

/// Lanes of f64 with masks: the few operations the scan needs, for each instruction set.
///
/// The methods are tiny and always inlined into a function compiled for the instruction set, so they
/// become single instructions. A lane mask is a `Mask`; linear sample indices ride in `Index` lanes.
pub(super) trait Lanes: Copy {
    /// Number of lanes.
    const N: usize;
    /// One flag per lane.
    type Mask: Copy;
    /// One linear sample index per lane.
    type Index: Copy;
    fn splat(v: f64) -> Self;
    /// `0, 1, …, N − 1`.
    fn iota() -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn abs(self) -> Self;
    /// `self ≥ o` (false for NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// `self > o` (false for NaN) in the lanes of `m`.
    fn gt_in(self, o: Self, m: Self::Mask) -> Self::Mask;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The first `n` lanes (all of them when `n ≥ N`).
    fn first(n: usize) -> Self::Mask;
    /// The lanes of `m` read from `ptr`, the others 0.
    ///
    /// # Safety
    /// Each lane `i` of `m` must be readable at `ptr + i`; the other lanes are never read.
    unsafe fn load(ptr: *const f64, m: Self::Mask) -> Self;
    /// The lanes of `m` read from `ptr` as f32 and widened (exactly) to f64, the others 0.
    ///
    /// # Safety
    /// Each lane `i` of `m` must be readable at `ptr + i`; the other lanes are never read.
    unsafe fn load32(ptr: *const f32, m: Self::Mask) -> Self;
    /// `m ? a : b` lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `i, i + 1, …, i + N − 1`.
    fn indices(i: usize) -> Self::Index;
    /// `m ? a : b` lane by lane.
    fn select_index(m: Self::Mask, a: Self::Index, b: Self::Index) -> Self::Index;
    /// The lanes' largest error (−∞ when none was taken), and the smallest index among the lanes that have
    /// it.
    fn worst(error: Self, index: Self::Index) -> Option<(f64, usize)>;
}

/// A stored height: f64, or f32 (a compact copy of the grid, half the memory traffic), read into f64 lanes.
/// The scan's arithmetic is the same for both: an f32 sample is widened exactly before it is measured.
pub(super) trait Height: Copy + Send + Sync {
    /// The lanes of `m` read from `ptr`, the others 0.
    ///
    /// # Safety
    /// Each lane `i` of `m` must be readable at `ptr + i`; the other lanes are never read.
    unsafe fn load<L: Lanes>(ptr: *const Self, m: L::Mask) -> L;
}

impl Height for f64 {
    #[inline(always)]
    unsafe fn load<L: Lanes>(ptr: *const f64, m: L::Mask) -> L {
        // SAFETY: the caller's guarantee, passed on.
        unsafe { L::load(ptr, m) }
    }
}

impl Height for f32 {
    #[inline(always)]
    unsafe fn load<L: Lanes>(ptr: *const f32, m: L::Mask) -> L {
        // SAFETY: the caller's guarantee, passed on.
        unsafe { L::load32(ptr, m) }
    }
}

/// One lane, for processors without the vector instruction sets below.
#[derive(Clone, Copy)]
struct Scalar(f64);

impl Lanes for Scalar {
    const N: usize = 1;
    type Mask = bool;
    type Index = usize;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Scalar(v)
    }
    #[inline(always)]
    fn iota() -> Self {
        Scalar(0.0)
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Scalar(self.0 + o.0)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Scalar(self.0 - o.0)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Scalar(self.0 * o.0)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Scalar(self.0.abs())
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self.0 >= o.0
    }
    #[inline(always)]
    fn gt_in(self, o: Self, m: bool) -> bool {
        m && self.0 > o.0
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn first(n: usize) -> bool {
        n > 0
    }
    #[inline(always)]
    unsafe fn load(ptr: *const f64, m: bool) -> Self {
        // SAFETY: the caller guarantees that a live lane is readable.
        Scalar(if m { unsafe { *ptr } } else { 0.0 })
    }
    #[inline(always)]
    unsafe fn load32(ptr: *const f32, m: bool) -> Self {
        // SAFETY: the caller guarantees that a live lane is readable.
        Scalar(if m { f64::from(unsafe { *ptr }) } else { 0.0 })
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn indices(i: usize) -> usize {
        i
    }
    #[inline(always)]
    fn select_index(m: bool, a: usize, b: usize) -> usize {
        if m { a } else { b }
    }
    fn worst(error: Self, index: usize) -> Option<(f64, usize)> {
        (error.0 > f64::NEG_INFINITY).then_some((error.0, index))
    }
}

/// The lanes of a vector merged: the largest error, then the smallest index.
#[cfg(target_arch = "x86_64")]
fn merge_lanes(error: &[f64], index: &[i64]) -> Option<(f64, usize)> {
    let mut best: Option<(f64, usize)> = None;
    for (&e, &i) in error.iter().zip(index) {
        if e > f64::NEG_INFINITY && best.is_none_or(|(b, j)| e > b || (e == b && (i as usize) < j)) {
            best = Some((e, i as usize));
        }
    }
    best
}

/// Four AVX2 lanes. Only made and used inside functions compiled for AVX2, on processors that have it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx2(std::arch::x86_64::__m256d);

// SAFETY (every `unsafe` block in this impl): the intrinsics need AVX2, and `Avx2` values exist only in
// code that runs where the processor has it (`worst_sample` checks before calling `scan_avx2`).
#[cfg(target_arch = "x86_64")]
impl Lanes for Avx2 {
    const N: usize = 4;
    type Mask = std::arch::x86_64::__m256d;
    type Index = std::arch::x86_64::__m256i;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_set1_pd(v) })
    }
    #[inline(always)]
    fn iota() -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_setr_pd(0.0, 1.0, 2.0, 3.0) })
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_add_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_sub_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_mul_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        use std::arch::x86_64::*;
        Avx2(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        use std::arch::x86_64::*;
        unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn gt_in(self, o: Self, m: Self::Mask) -> Self::Mask {
        use std::arch::x86_64::*;
        unsafe { _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0), m) }
    }
    #[inline(always)]
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        unsafe { std::arch::x86_64::_mm256_and_pd(a, b) }
    }
    #[inline(always)]
    fn first(n: usize) -> Self::Mask {
        use std::arch::x86_64::*;
        let n = n.min(4) as i64;
        unsafe {
            _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_set1_epi64x(n), _mm256_setr_epi64x(0, 1, 2, 3)))
        }
    }
    #[inline(always)]
    unsafe fn load(ptr: *const f64, m: Self::Mask) -> Self {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees that the live lanes are readable; masked lanes are never read.
        Avx2(unsafe { _mm256_maskload_pd(ptr, _mm256_castpd_si256(m)) })
    }
    #[inline(always)]
    unsafe fn load32(ptr: *const f32, m: Self::Mask) -> Self {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees that the live lanes are readable; masked lanes are never read. The
        // 64-bit lane masks are narrowed to 32 bits (their low halves, all ones or all zeros).
        unsafe {
            let narrow = _mm256_permutevar8x32_epi32(
                _mm256_castpd_si256(m),
                _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0),
            );
            Avx2(_mm256_cvtps_pd(_mm_maskload_ps(ptr, _mm256_castsi256_si128(narrow))))
        }
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Avx2(unsafe { std::arch::x86_64::_mm256_blendv_pd(b.0, a.0, m) })
    }
    #[inline(always)]
    fn indices(i: usize) -> Self::Index {
        use std::arch::x86_64::*;
        unsafe { _mm256_add_epi64(_mm256_set1_epi64x(i as i64), _mm256_setr_epi64x(0, 1, 2, 3)) }
    }
    #[inline(always)]
    fn select_index(m: Self::Mask, a: Self::Index, b: Self::Index) -> Self::Index {
        use std::arch::x86_64::*;
        unsafe { _mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(b), _mm256_castsi256_pd(a), m)) }
    }
    fn worst(error: Self, index: Self::Index) -> Option<(f64, usize)> {
        use std::arch::x86_64::*;
        let (mut e, mut i) = ([0.0; 4], [0i64; 4]);
        // SAFETY: both arrays hold four 64-bit lanes.
        unsafe {
            _mm256_storeu_pd(e.as_mut_ptr(), error.0);
            _mm256_storeu_si256(i.as_mut_ptr().cast(), index);
        }
        merge_lanes(&e, &i)
    }
}

/// Eight AVX-512 lanes. Only made and used inside functions compiled for AVX-512F, on processors that
/// have it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx512(std::arch::x86_64::__m512d);

// SAFETY (every `unsafe` block in this impl): the intrinsics need AVX-512F, and `Avx512` values exist only
// in code that runs where the processor has it (`worst_sample` checks before calling `scan_avx512`).
#[cfg(target_arch = "x86_64")]
impl Lanes for Avx512 {
    const N: usize = 8;
    type Mask = std::arch::x86_64::__mmask8;
    type Index = std::arch::x86_64::__m512i;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_set1_pd(v) })
    }
    #[inline(always)]
    fn iota() -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0) })
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_add_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_sub_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_mul_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        use std::arch::x86_64::*;
        unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn gt_in(self, o: Self, m: Self::Mask) -> Self::Mask {
        use std::arch::x86_64::*;
        unsafe { _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(m, self.0, o.0) }
    }
    #[inline(always)]
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        a & b
    }
    #[inline(always)]
    fn first(n: usize) -> Self::Mask {
        if n >= 8 { 0xff } else { (1u8 << n) - 1 }
    }
    #[inline(always)]
    unsafe fn load(ptr: *const f64, m: Self::Mask) -> Self {
        // SAFETY: the caller guarantees that the live lanes are readable; masked lanes are never read.
        Avx512(unsafe { std::arch::x86_64::_mm512_maskz_loadu_pd(m, ptr) })
    }
    #[inline(always)]
    unsafe fn load32(ptr: *const f32, m: Self::Mask) -> Self {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees that the live lanes are readable; masked lanes (including the upper
        // eight of the sixteen) are never read.
        unsafe {
            let v = _mm512_maskz_loadu_ps(__mmask16::from(m), ptr);
            Avx512(_mm512_cvtps_pd(_mm512_castps512_ps256(v)))
        }
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Avx512(unsafe { std::arch::x86_64::_mm512_mask_mov_pd(b.0, m, a.0) })
    }
    #[inline(always)]
    fn indices(i: usize) -> Self::Index {
        use std::arch::x86_64::*;
        unsafe { _mm512_add_epi64(_mm512_set1_epi64(i as i64), _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7)) }
    }
    #[inline(always)]
    fn select_index(m: Self::Mask, a: Self::Index, b: Self::Index) -> Self::Index {
        unsafe { std::arch::x86_64::_mm512_mask_mov_epi64(b, m, a) }
    }
    fn worst(error: Self, index: Self::Index) -> Option<(f64, usize)> {
        use std::arch::x86_64::*;
        let (mut e, mut i) = ([0.0; 8], [0i64; 8]);
        // SAFETY: both arrays hold eight 64-bit lanes.
        unsafe {
            _mm512_storeu_pd(e.as_mut_ptr(), error.0);
            _mm512_storeu_si512(i.as_mut_ptr().cast(), index);
        }
        merge_lanes(&e, &i)
    }
}

/// The worst sample so far, in lanes: each lane takes a sample only if its error is strictly larger, so it
/// keeps its first (smallest) index among equal errors.
#[derive(Clone, Copy)]
struct Worst<L: Lanes> {
    error: L,
    index: L::Index,
}

impl<L: Lanes> Worst<L> {
    #[inline(always)]
    fn new() -> Self {
        Worst { error: L::splat(f64::NEG_INFINITY), index: L::indices(0) }
    }

    /// Takes the samples `z` of the lanes `live`, against the plane heights `plane`, at linear indices
    /// `first, first + 1, …`.
    #[inline(always)]
    fn take(&mut self, z: L, plane: L, live: L::Mask, first: usize) {
        let e = z.sub(plane).abs();
        let take = e.gt_in(self.error, live);
        self.error = L::select(take, e, self.error);
        self.index = L::select_index(take, L::indices(first), self.index);
    }

    /// `(error, column, row)` of the worst sample.
    #[inline(always)]
    fn get(&self, width: usize) -> Option<(f64, u32, u32)> {
        let (error, index) = L::worst(self.error, self.index)?;
        Some((error, (index % width) as u32, (index / width) as u32))
    }

    /// `(error, column, row)` of the worst sample of `self` and `other` (kept from other samples): the
    /// larger error, then the smaller index, so the split into two changes nothing.
    #[inline(always)]
    fn get_with(&self, other: &Self, width: usize) -> Option<(f64, u32, u32)> {
        let best = match (L::worst(self.error, self.index), L::worst(other.error, other.index)) {
            (Some(a), Some(b)) => Some(if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) { b } else { a }),
            (a, None) => a,
            (None, b) => b,
        };
        best.map(|(error, index)| (error, (index % width) as u32, (index / width) as u32))
    }
}

/// `ceil(v)` as an index, 0 for negative values.
#[inline(always)]
pub(super) fn ceil_index(v: f64) -> usize {
    if v <= 0.0 {
        return 0;
    }
    let t = v as usize;
    if (t as f64) < v { t + 1 } else { t }
}

/// `floor(v)` as a signed index.
#[inline(always)]
pub(super) fn floor_index(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v { t - 1 } else { t }
}

/// A band of rows, both ends included.
pub(super) type Rows = (usize, usize);

/// Every row.
pub(super) const ALL_ROWS: Rows = (0, usize::MAX);

/// The worst sample of the triangle with corners `(column, row, height)` in the band `rows`: `(error,
/// column, row)`, or `None` if no sample lies there (or all that do are NaN, not samples). `z` is the
/// `width × height` grid, row-major. The worst sample of a triangle is the [`worse`] of its bands'.
pub(super) fn worst_sample<S: Height>(
    tri: [[f64; 3]; 3],
    rows: Rows,
    width: usize,
    height: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the processor has AVX-512F, checked just above.
            return unsafe { scan_avx512(tri, rows, width, height, z) };
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2, checked just above.
            return unsafe { scan_avx2(tri, rows, width, height, z) };
        }
    }
    scan::<Scalar, S>(tri, rows, width, height, z)
}

/// The worse of two samples `(error, column, row)`: the larger error, then the first in row-major order.
pub(super) fn worse(a: Option<(f64, u32, u32)>, b: Option<(f64, u32, u32)>) -> Option<(f64, u32, u32)> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.0 > a.0 || (b.0 == a.0 && (b.2, b.1) < (a.2, a.1)) { b } else { a }),
        (a, None) => a,
        (None, b) => b,
    }
}

/// [`worst_sample`] in AVX2 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn scan_avx2<S: Height>(
    tri: [[f64; 3]; 3],
    rows: Rows,
    width: usize,
    height: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    scan::<Avx2, S>(tri, rows, width, height, z)
}

/// [`worst_sample`] in AVX-512 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn scan_avx512<S: Height>(
    tri: [[f64; 3]; 3],
    rows: Rows,
    width: usize,
    height: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    scan::<Avx512, S>(tri, rows, width, height, z)
}

/// The body of [`worst_sample`], inlined into each of its versions.
#[inline(always)]
fn scan<L: Lanes, S: Height>(
    tri: [[f64; 3]; 3],
    rows: Rows,
    width: usize,
    height: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    // The rows `first..end` of the band that are in the grid.
    let (first, end) = (rows.0, height.min(rows.1.saturating_add(1)));
    let [a, b, c] = tri;
    // Plane z = p x + q y + r through the three corners.
    let (ux, uy, uz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    let (vx, vy, vz) = (c[0] - a[0], c[1] - a[1], c[2] - a[2]);
    let det = ux * vy - uy * vx;
    if det.abs() < 1e-12 {
        return None;
    }
    let p = (uz * vy - uy * vz) / det;
    let q = (ux * vz - uz * vx) / det;
    let r = a[2] - p * a[0] - q * a[1];
    let plane = Plane { p, q, r };
    let lo_x = a[0].min(b[0]).min(c[0]);
    let hi_x = a[0].max(b[0]).max(c[0]);
    let x0 = ceil_index(lo_x - 1e-9);
    let x1 = floor_index(hi_x + 1e-9);
    if x1 < 0 || x0 >= width {
        return None;
    }
    let x1 = (x1 as usize).min(width - 1);
    if x0 > x1 {
        return None;
    }
    // Narrow triangles walk their box in vector lanes, the scalar version walks rows.
    if L::N > 1 && x1 - x0 < NARROW_COLUMNS {
        // Counter-clockwise corners, so that inside is where all three edge functions are ≥ 0.
        let corners = if det > 0.0 { [a, b, c] } else { [a, c, b] };
        scan_box::<L, S>(corners, plane, x0, x1 - x0 + 1, (first, end), width, z)
    } else {
        scan_rows::<L, S>([a, b, c], plane, (first, end), width, z)
    }
}

/// The plane `z = p x + q y + r`.
#[derive(Clone, Copy)]
struct Plane {
    p: f64,
    q: f64,
    r: f64,
}

/// Most vectors per row of a narrow triangle's box.
const BOX_CHUNKS: usize = NARROW_COLUMNS;

/// [`scan`] of a narrow triangle (counter-clockwise corners): the rows `first..end` of its box from column
/// `x0`, `n` columns wide, with the edge functions as lane masks.
#[inline(always)]
fn scan_box<L: Lanes, S: Height>(
    corners: [[f64; 3]; 3],
    plane: Plane,
    x0: usize,
    n: usize,
    (first, end): (usize, usize),
    width: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    let lo_y = corners[0][1].min(corners[1][1]).min(corners[2][1]);
    let hi_y = corners[0][1].max(corners[1][1]).max(corners[2][1]);
    let y0 = ceil_index(lo_y - 1e-9).max(first);
    let y1 = floor_index(hi_y + 1e-9);
    if y1 < 0 || y0 >= end {
        return None;
    }
    let y1 = (y1 as usize).min(end - 1);
    if y0 > y1 {
        return None;
    }
    // Edge k from corner k to corner k + 1: E(x, y) = dx (y − y_k) − dy (x − x_k), ≥ 0 inside. Products of
    // whole cells are exact; the slack only matters for corners that are not.
    let mut edge = [(0.0, 0.0, 0.0, 0.0); 3];
    for (k, e) in edge.iter_mut().enumerate() {
        let (s, t) = (corners[k], corners[(k + 1) % 3]);
        let (dx, dy) = (t[0] - s[0], t[1] - s[1]);
        *e = (dx, dy, s[1], -1e-9 * (dx.abs() + dy.abs()));
    }
    let chunks = n.div_ceil(L::N);
    // Per chunk of columns: the x term of each edge function, `p x`, and the lanes inside the box.
    let mut ex = [[L::splat(0.0); 3]; BOX_CHUNKS];
    let mut px = [L::splat(0.0); BOX_CHUNKS];
    let mut in_box = [L::first(0); BOX_CHUNKS];
    for ch in 0..chunks {
        let x = L::splat((x0 + ch * L::N) as f64).add(L::iota());
        for k in 0..3 {
            ex[ch][k] = L::splat(edge[k].1).mul(x.sub(L::splat(corners[k][0])));
        }
        px[ch] = L::splat(plane.p).mul(x);
        in_box[ch] = L::first(n - ch * L::N);
    }
    let slack = edge.map(|e| L::splat(e.3));
    let mut worst = Worst::<L>::new();
    for y in y0..=y1 {
        let yf = y as f64;
        let ey = edge.map(|e| L::splat(e.0 * (yf - e.2)));
        let base = L::splat(plane.q * yf + plane.r);
        let row = y * width + x0;
        for ch in 0..chunks {
            let mut live = in_box[ch];
            for k in 0..3 {
                live = L::and(live, ey[k].sub(ex[ch][k]).ge(slack[k]));
            }
            let at = row + ch * L::N;
            // SAFETY: a live lane is a column of the box, `x0 ≤ x ≤ x1 < width`, in row `y < height`, so
            // inside `z` (checked by the slice below).
            let samples = unsafe { S::load::<L>(z[at..row + n].as_ptr(), live) };
            worst.take(samples, base.add(px[ch]), live, at);
        }
    }
    worst.get(width)
}

/// [`scan`] of any triangle: each of the rows `first..end` between its two edges.
#[inline(always)]
fn scan_rows<L: Lanes, S: Height>(
    corners: [[f64; 3]; 3],
    plane: Plane,
    (first, end): (usize, usize),
    width: usize,
    z: &[S],
) -> Option<(f64, u32, u32)> {
    // Walk the rows between the long edge (top to bottom vertex) and the two short ones.
    let mut v = corners.map(|c| (c[0], c[1]));
    v.sort_by(|m, n| m.1.total_cmp(&n.1));
    let [v0, v1, v2] = v;
    if v2.1 <= v0.1 {
        return None;
    }
    let inv_long = (v2.0 - v0.0) / (v2.1 - v0.1);
    let inv_01 = if v1.1 > v0.1 { (v1.0 - v0.0) / (v1.1 - v0.1) } else { 0.0 };
    let inv_12 = if v2.1 > v1.1 { (v2.0 - v1.0) / (v2.1 - v1.1) } else { 0.0 };
    let y0 = ceil_index(v0.1).max(first);
    let y1 = floor_index(v2.1);
    if y1 < 0 || end == 0 {
        return None;
    }
    let y1 = (y1 as usize).min(end - 1);
    let p = L::splat(plane.p);
    let (mut worst, mut other) = (Worst::<L>::new(), Worst::<L>::new());
    for y in y0..=y1 {
        let yf = y as f64;
        let xl = v0.0 + (yf - v0.1) * inv_long;
        let xs = if yf < v1.1 { v0.0 + (yf - v0.1) * inv_01 } else { v1.0 + (yf - v1.1) * inv_12 };
        let (lo, hi) = if xl < xs { (xl, xs) } else { (xs, xl) };
        let x0 = ceil_index(lo - 1e-9);
        let x1 = floor_index(hi + 1e-9);
        if x1 < 0 {
            continue;
        }
        let x1 = (x1 as usize).min(width - 1);
        if x0 > x1 {
            continue;
        }
        let row = &z[y * width + x0..=y * width + x1];
        let base = L::splat(plane.q * yf + plane.r);
        let mut i = 0;
        // Two vectors at a time, into two running worsts, so that a vector's comparison does not wait on
        // the previous one's (the whole rows of large triangles are most of a smooth map's scan).
        let all = L::first(L::N);
        while i + 2 * L::N <= row.len() {
            let xa = L::splat((x0 + i) as f64).add(L::iota());
            let xb = xa.add(L::splat(L::N as f64));
            // SAFETY: both vectors' lanes are `i ≤ k < i + 2 N ≤ row.len()`, inside `row`.
            let (sa, sb) = unsafe {
                (S::load::<L>(row.as_ptr().add(i), all), S::load::<L>(row.as_ptr().add(i + L::N), all))
            };
            worst.take(sa, base.add(p.mul(xa)), all, y * width + x0 + i);
            other.take(sb, base.add(p.mul(xb)), all, y * width + x0 + i + L::N);
            i += 2 * L::N;
        }
        while i < row.len() {
            let live = L::first(row.len() - i);
            let x = L::splat((x0 + i) as f64).add(L::iota());
            // SAFETY: the live lanes are `i ≤ k < row.len()`, inside `row`.
            let samples = unsafe { S::load::<L>(row.as_ptr().add(i), live) };
            worst.take(samples, base.add(p.mul(x)), live, y * width + x0 + i);
            i += L::N;
        }
    }
    worst.get_with(&other, width)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The worst sample by definition: every sample inside the closed triangle (by exact edge tests on
    /// whole-cell corners), its error against `(q y + r) + p x`, the first of equal errors.
    fn reference(tri: [[f64; 3]; 3], width: usize, height: usize, z: &[f64]) -> Option<(f64, u32, u32)> {
        let [a, b, c] = tri;
        let det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if det.abs() < 1e-12 {
            return None;
        }
        let (ux, uy, uz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
        let (vx, vy, vz) = (c[0] - a[0], c[1] - a[1], c[2] - a[2]);
        let p = (uz * vy - uy * vz) / det;
        let q = (ux * vz - uz * vx) / det;
        let r = a[2] - p * a[0] - q * a[1];
        let side = |s: [f64; 3], t: [f64; 3], x: f64, y: f64| {
            (t[0] - s[0]) * (y - s[1]) - (t[1] - s[1]) * (x - s[0])
        };
        let mut best: Option<(f64, u32, u32)> = None;
        for y in 0..height {
            for x in 0..width {
                let (xf, yf) = (x as f64, y as f64);
                let e = [side(a, b, xf, yf), side(b, c, xf, yf), side(c, a, xf, yf)];
                let inside = e.iter().all(|&e| e * det.signum() >= 0.0);
                let error = (z[y * width + x] - ((q * yf + r) + p * xf)).abs();
                if inside && !error.is_nan() && best.is_none_or(|(b, ..)| error > b) {
                    best = Some((error, x as u32, y as u32));
                }
            }
        }
        best
    }

    #[test]
    fn every_version_finds_the_worst_sample_by_definition() {
        let (w, h) = (97, 61);
        // Few distinct heights, so that equal errors are common, and some NaN (not samples).
        let z: Vec<f64> =
            (0..w * h)
                .map(|k| {
                    if k % 31 == 7 {
                        f64::NAN
                    } else {
                        ((k * 7919) % 13) as f64 * 0.25 + (k % w) as f64 * 0.01
                    }
                })
                .collect();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as f64
        };
        let (mut narrow, mut wide, mut vector_runs, mut bands_checked) = (0, 0, 0, 0);
        for case in 0..3000 {
            // Small triangles most of the time (the narrow walk), large ones otherwise.
            let span = if case % 3 == 0 { w } else { 12 };
            let (cx, cy) = (next(w), next(h));
            let tri = [(); 3].map(|_| {
                let x = (cx + next(span) - (span / 2) as f64).clamp(0.0, (w - 1) as f64);
                let y = (cy + next(span) - (span / 2) as f64).clamp(0.0, (h - 1) as f64);
                [x, y, next(5) * 0.5]
            });
            let expected = reference(tri, w, h, &z);
            // Split into bands of rows, the worse of the bands' is the triangle's.
            let band = 1 + case % 7;
            let banded = (0..h).step_by(band).map(|y| worst_sample(tri, (y, y + band - 1), w, h, &z));
            assert_eq!(banded.fold(None, worse), expected, "bands of {band} rows, case {case}");
            bands_checked += 1;
            let width_of = tri.iter().map(|v| v[0]).fold(f64::NEG_INFINITY, f64::max)
                - tri.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min);
            if (width_of as usize) < NARROW_COLUMNS {
                narrow += 1
            } else {
                wide += 1
            }
            assert_eq!(
                scan::<Scalar, f64>(tri, ALL_ROWS, w, h, &z),
                expected,
                "scalar, case {case}: {tri:?}"
            );
            assert_eq!(worst_sample(tri, ALL_ROWS, w, h, &z), expected, "case {case}");
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has AVX2.
                assert_eq!(
                    unsafe { scan_avx2(tri, ALL_ROWS, w, h, &z) },
                    expected,
                    "AVX2, case {case}: {tri:?}"
                );
                vector_runs += 1;
            }
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has AVX-512F.
                assert_eq!(
                    unsafe { scan_avx512(tri, ALL_ROWS, w, h, &z) },
                    expected,
                    "AVX-512, case {case}: {tri:?}"
                );
                vector_runs += 1;
            }
        }
        assert!(bands_checked > 1000, "{bands_checked} banded scans");
        assert!(narrow > 1000 && wide > 500, "{narrow} narrow and {wide} wide triangles");
        println!("{narrow} narrow, {wide} wide triangles; {vector_runs} vector runs");
    }

    #[test]
    fn a_compact_copy_gives_the_worst_sample_of_its_widened_heights() {
        // Heights that f32 rounds, some NaN: the f32 scan (every version) is the f64 scan of the copy widened.
        let (w, h) = (83, 57);
        let z: Vec<f32> = (0..w * h)
            .map(|k| {
                if k % 29 == 3 { f32::NAN } else { (((k * 7919) % 17) as f64 * 0.1 + k as f64 * 1e-3) as f32 }
            })
            .collect();
        let wide: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as f64
        };
        for case in 0..2000 {
            let span = if case % 2 == 0 { w } else { 10 };
            let (cx, cy) = (next(w), next(h));
            let tri = [(); 3].map(|_| {
                let x = (cx + next(span) - (span / 2) as f64).clamp(0.0, (w - 1) as f64);
                let y = (cy + next(span) - (span / 2) as f64).clamp(0.0, (h - 1) as f64);
                [x, y, next(7) * 0.3]
            });
            let expected = reference(tri, w, h, &wide);
            assert_eq!(worst_sample(tri, ALL_ROWS, w, h, &z), expected, "case {case}");
            assert_eq!(scan::<Scalar, f32>(tri, ALL_ROWS, w, h, &z), expected, "scalar, case {case}");
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has AVX2.
                assert_eq!(unsafe { scan_avx2(tri, ALL_ROWS, w, h, &z) }, expected, "AVX2, case {case}");
            }
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has AVX-512F.
                assert_eq!(unsafe { scan_avx512(tri, ALL_ROWS, w, h, &z) }, expected, "AVX-512, case {case}");
            }
        }
    }

    #[test]
    fn corners_off_the_grid_lose_no_sample_on_an_edge() {
        // A square split along its diagonal, corners at half cells: every sample is in one of the two
        // triangles (those on the diagonal in both), and the worst is found whichever holds it.
        let (w, h) = (20, 20);
        let mut z = vec![0.0; w * h];
        for (x, y) in [(5, 5), (12, 12), (3, 15), (15, 3)] {
            z[y * w + x] = 1.0;
            let tris = [
                [[0.5, 0.5, 0.0], [18.5, 0.5, 0.0], [18.5, 18.5, 0.0]],
                [[0.5, 0.5, 0.0], [18.5, 18.5, 0.0], [0.5, 18.5, 0.0]],
            ];
            let found: Vec<_> = tris.iter().filter_map(|&t| worst_sample(t, ALL_ROWS, w, h, &z)).collect();
            assert!(found.contains(&(1.0, x as u32, y as u32)), "({x}, {y}): {found:?}");
            z[y * w + x] = 0.0;
        }
    }
}
