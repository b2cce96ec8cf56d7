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

use crate::model::trig;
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
}

/// Number of stream slots reserved per replicate (room for future streams).
pub const STREAMS_PER_REPLICATE: u64 = 16;

/// ChaCha stream id of `stream` for `replicate`.
pub fn stream_id(replicate: u64, stream: Stream) -> u64 {
    replicate
        .wrapping_mul(STREAMS_PER_REPLICATE)
        .wrapping_add(stream as u64)
}

/// A sequential reader of one noise stream, seekable to any sample index.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rng: ChaCha8Rng,
    /// Index of the next sample `next()` returns.
    index: u64,
    /// The second member of the current Box–Muller pair, if pending.
    spare: Option<f64>,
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
            spare: None,
        }
    }

    /// Position the stream so that the next sample is number `index`.
    pub fn seek(&mut self, index: u64) {
        let pair = index / 2;
        self.rng.set_word_pos(pair as u128 * 4);
        self.index = pair * 2;
        self.spare = None;
        if index % 2 == 1 {
            self.next();
        }
    }

    /// Index of the sample the next call to [`NoiseStream::next`] returns.
    pub fn position(&self) -> u64 {
        self.index
    }

    /// The next N(0, 1) sample.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.index += 1;
        if let Some(z) = self.spare.take() {
            return z;
        }
        let a = self.rng.next_u64();
        let b = self.rng.next_u64();
        // 53-bit uniforms: u1 in (0, 1] (never 0, so ln is finite), u2 in [0, 1).
        let u1 = ((a >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
        let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let r = (-2.0 * trig::ln_normal(u1)).sqrt();
        let (s, c) = trig::sin_cos_turns(u2);
        self.spare = Some(r * s);
        r * c
    }

    /// Sample number `index` of this stream (seeks).
    pub fn at(&mut self, index: u64) -> f64 {
        self.seek(index);
        self.next()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    /// changes every campaign's turbulence and must show here (STYLE.md P4).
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
