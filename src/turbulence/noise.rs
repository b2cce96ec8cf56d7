//! Seeded, addressed white noise.
//!
//! Every draw has an address (seed, stream, index): the generator is ChaCha8
//! (`rand_chacha`, value-stable across versions by its documentation) keyed by the
//! 64-bit seed (little-endian in the first 8 key bytes, the rest zero), with the
//! 64-bit ChaCha stream id chosen from (replicate, axis) and the word position from the
//! sample index. The Gaussian transform is our own Box–Muller, so no library upgrade
//! can change the numbers: sample pair m = ⌊k/2⌋ consumes exactly the four 32-bit words
//! 4m…4m+3 (two u64), z_{2m} = r cos θ, z_{2m+1} = r sin θ with
//! r = √(−2 ln u₁), u₁ ∈ (0, 1], θ = 2π u₂, u₂ ∈ [0, 1). A run's noise therefore never
//! depends on thread, integrator, step size or run order — only on its address.
//! ln and (sin θ, cos θ) are our own plain-IEEE functions ([`trig::ln_normal`],
//! [`trig::sin_cos_turns`]; fdlibm kernels, ≤ 2 ulp), not the C library's, whose
//! results may differ in the last bit between CPUs (glibc picks FMA variants at run
//! time) and versions: the same address gives the same bits on every machine.

use crate::numerics::trig;
use crate::numerics::{F64x4, Lanes, LANES};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// What a stream is used for (part of the stream address).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// White noise driving the u (longitudinal) filter.
    TurbU = 0,
    /// White noise driving the v (lateral) filter.
    TurbV = 1,
    /// White noise driving the w (vertical) filter.
    TurbW = 2,
    /// Stationary initial state of the u filter.
    InitU = 3,
    /// Stationary initial state of the v filter.
    InitV = 4,
    /// Stationary initial state of the w filter.
    InitW = 5,
    /// White noise driving the p_g (rotational) filter.
    TurbP = 6,
    /// Stationary initial state of the rotational filters.
    InitRot = 7,
    /// Discrete filter: the q_g lag's own innovations (beside the w filter's).
    TurbQ = 8,
    /// Discrete filter: the r_g lag's own innovations (beside the v filter's).
    TurbR = 9,
}

/// Number of stream slots reserved per replicate (room for future streams).
pub const STREAMS_PER_REPLICATE: u64 = 16;

/// ChaCha stream id of `stream` for `replicate`.
pub fn stream_id(replicate: u64, stream: Stream) -> u64 {
    replicate
        .wrapping_mul(STREAMS_PER_REPLICATE)
        .wrapping_add(stream as u64)
}

/// Samples made at a time: four Box–Muller pairs (16 words, one ChaCha block), whose
/// transforms run on SIMD lanes.
const GROUP: usize = 2 * LANES;

/// A sequential reader of one noise stream, seekable to any sample index.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rng: ChaCha8Rng,
    /// Index of the next sample `next()` returns.
    index: u64,
    /// Samples GROUP·g … GROUP·g + GROUP − 1 of the group g = `group`.
    buf: [f64; GROUP],
    /// The group in `buf` (`u64::MAX`: none yet); the generator stands at the words
    /// of group `group + 1`.
    group: u64,
}

fn key(seed: u64) -> [u8; 32] {
    let mut k = [0u8; 32];
    k[..8].copy_from_slice(&seed.to_le_bytes());
    k
}

impl NoiseStream {
    /// Stream `stream` of replicate `replicate` under campaign seed `seed`, at sample 0.
    pub fn new(seed: u64, replicate: u64, stream: Stream) -> Self {
        Self::with_id(seed, stream_id(replicate, stream))
    }

    /// Stream with an explicit ChaCha stream id.
    pub fn with_id(seed: u64, id: u64) -> Self {
        let mut rng = ChaCha8Rng::from_seed(key(seed));
        rng.set_stream(id);
        NoiseStream {
            rng,
            index: 0,
            buf: [0.0; GROUP],
            group: u64::MAX,
        }
    }

    /// Position the stream so that the next sample is number `index`.
    pub fn seek(&mut self, index: u64) {
        self.index = index;
    }

    /// Index of the sample the next call to [`NoiseStream::next`] returns.
    pub fn position(&self) -> u64 {
        self.index
    }

    /// The next N(0, 1) sample.
    #[allow(clippy::should_implement_trait)]
    #[inline]
    pub fn next(&mut self) -> f64 {
        let g = self.index / GROUP as u64;
        if g != self.group {
            self.fill(g);
        }
        let z = self.buf[(self.index % GROUP as u64) as usize];
        self.index += 1;
        z
    }

    /// Make the samples of group g: pairs 4g … 4g + 3, words 16g … 16g + 15.
    fn fill(&mut self, g: u64) {
        if g != self.group.wrapping_add(1) {
            self.rng.set_word_pos(g as u128 * (2 * GROUP) as u128);
        }
        let w: [u64; GROUP] = std::array::from_fn(|_| self.rng.next_u64());
        self.buf = box_muller(&w);
        self.group = g;
    }

    /// Sample number `index` of this stream (seeks).
    pub fn at(&mut self, index: u64) -> f64 {
        self.seek(index);
        self.next()
    }
}

/// Four Box–Muller pairs from their words (pair p: w[2p], w[2p + 1]): AVX-compiled when
/// the CPU has AVX (and the build does not assume it), else on [`F64x4`]; the same bits.
#[inline(always)]
fn box_muller(w: &[u64; GROUP]) -> [f64; GROUP] {
    crate::numerics::avx_or_portable(
        #[inline(always)]
        || box_muller_lanes::<crate::numerics::F64x4Avx>(w),
        #[inline(always)]
        || box_muller_lanes::<F64x4>(w),
    )
}

/// Pair p: 53-bit uniforms u1 ∈ (0, 1] (never 0, so ln is finite) and u2 ∈ [0, 1),
/// r = √(−2 ln u1), z_2p = r cos 2πu2, z_2p+1 = r sin 2πu2; the transforms lane-wise.
#[inline(always)]
fn box_muller_lanes<T: Lanes>(w: &[u64; GROUP]) -> [f64; GROUP] {
    const INV_2_53: f64 = 1.0 / (1u64 << 53) as f64;
    let u1: [f64; LANES] = std::array::from_fn(|p| ((w[2 * p] >> 11) + 1) as f64 * INV_2_53);
    let u2: [f64; LANES] = std::array::from_fn(|p| (w[2 * p + 1] >> 11) as f64 * INV_2_53);
    let ln_u1: [f64; LANES] = (trig::ln_normal_lanes::<T>(u1) * -2.0).into();
    let (s, c) = trig::sin_cos_turns_lanes::<T>(u2);
    let mut z = [0.0; GROUP];
    for p in 0..LANES {
        let r = ln_u1[p].sqrt();
        z[2 * p] = r * c[p];
        z[2 * p + 1] = r * s[p];
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar Box–Muller pair of words (a, b), as the stream was first written.
    fn pair_scalar(a: u64, b: u64) -> (f64, f64) {
        let u1 = ((a >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
        let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let r = (-2.0 * trig::ln_normal(u1)).sqrt();
        let (s, c) = trig::sin_cos_turns(u2);
        (r * c, r * s)
    }

    /// The lane-wise transform (dispatched: AVX on this CPU if it has it; and portable)
    /// equals the scalar one bit for bit: random words, and the edges u1 = 2⁻⁵³ and 1,
    /// u2 = 0 and the quarter-turn ties (4u2 = k + ½, where rounding picks the quadrant).
    #[test]
    fn lane_transform_equals_scalar_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        // 4·u2 = k + ½ exactly: b >> 11 = (2k + 1)·2⁵⁰.
        let tie = |k: u64| (2 * k + 1) << 61;
        let mut groups: Vec<[u64; GROUP]> = (0..20_000)
            .map(|_| std::array::from_fn(|_| rng.next_u64()))
            .collect();
        groups.push([0, 0, u64::MAX, tie(0), 0, tie(1), u64::MAX, tie(2)]);
        groups.push([
            1 << 11,
            tie(3),
            5 << 11,
            (1 << 11) - 1,
            0,
            u64::MAX,
            0,
            1 << 11,
        ]);
        for w in &groups {
            let lanes = [box_muller(w), box_muller_lanes::<F64x4>(w)];
            for p in 0..LANES {
                let (c, s) = pair_scalar(w[2 * p], w[2 * p + 1]);
                for z in &lanes {
                    assert_eq!(z[2 * p].to_bits(), c.to_bits(), "{w:?} pair {p}");
                    assert_eq!(z[2 * p + 1].to_bits(), s.to_bits(), "{w:?} pair {p}");
                }
            }
        }
    }

    #[test]
    fn seek_equals_sequential() {
        let mut a = NoiseStream::new(42, 3, Stream::TurbW);
        let seq: Vec<f64> = (0..101).map(|_| a.next()).collect();
        let mut b = NoiseStream::new(42, 3, Stream::TurbW);
        for k in [0u64, 1, 2, 7, 50, 99, 100, 3] {
            assert_eq!(b.at(k), seq[k as usize], "index {k}");
        }
    }

    #[test]
    fn streams_are_distinct() {
        let mut u = NoiseStream::new(1, 0, Stream::TurbU);
        let mut v = NoiseStream::new(1, 0, Stream::TurbV);
        let mut u1 = NoiseStream::new(1, 1, Stream::TurbU);
        let mut s2 = NoiseStream::new(2, 0, Stream::TurbU);
        let x = u.next();
        assert_ne!(x, v.next());
        assert_ne!(x, u1.next());
        assert_ne!(x, s2.next());
    }

    /// Moments of 400 000 draws: mean within 4.5 SE of 0, variance within 4.5 SE of 1,
    /// kurtosis near 3 (the transform is Gaussian, not merely unit variance).
    #[test]
    fn gaussian_moments() {
        let n = 400_000;
        let mut s = NoiseStream::new(7, 0, Stream::TurbU);
        let (mut m1, mut m2, mut m4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = s.next();
            m1 += z;
            m2 += z * z;
            m4 += z * z * z * z;
        }
        let nf = n as f64;
        let (m1, m2, m4) = (m1 / nf, m2 / nf, m4 / nf);
        assert!(m1.abs() < 4.5 / nf.sqrt(), "mean {m1}");
        assert!((m2 - 1.0).abs() < 4.5 * (2.0 / nf).sqrt(), "var {m2}");
        assert!(
            (m4 - 3.0).abs() < 4.5 * (96.0 / nf).sqrt(),
            "4th moment {m4}"
        );
    }
}

#[cfg(test)]
mod golden {
    use super::*;

    /// Golden first draws of stream (seed 42, replicate 0, TurbU) and (42, 0, TurbW):
    /// any change of generator, key derivation, stream addressing or Gaussian transform
    /// changes every campaign's turbulence and must show here (docs/design/style.md §5 P4).
    #[test]
    fn golden_first_draws() {
        let mut u = NoiseStream::new(42, 0, Stream::TurbU);
        let got: Vec<f64> = (0..8).map(|_| u.next()).collect();
        let mut w = NoiseStream::new(42, 0, Stream::TurbW);
        let got_w: Vec<f64> = (0..4).map(|_| w.next()).collect();
        println!("{got:?}\n{got_w:?}");
        assert_eq!(got, GOLDEN_U);
        assert_eq!(got_w, GOLDEN_W);
    }

    // Pinned 2026-12-13 (issue 4), rand_chacha 0.9.0 ChaCha8, own Box–Muller; re-pinned
    // 2026-12-14 (issue 7) when ln and sin/cos became our own plain-IEEE functions
    // instead of glibc's: the values moved in the last bits only (e.g. draw 0 was
    // -0.32306321556171397 with glibc's ln and sincos).
    const GOLDEN_U: [f64; 8] = [
        -0.323063215561714,
        1.4160769148196728,
        -0.8020521990853563,
        0.8770910483097362,
        0.5644819662670518,
        0.25389075835135,
        -0.12376581575175782,
        1.188021752240584,
    ];
    const GOLDEN_W: [f64; 4] = [
        -1.6593901439559944,
        -0.45869233754595207,
        -0.9430055845291458,
        -0.543256983946452,
    ];
}
