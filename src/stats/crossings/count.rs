//! One record's crossing statistics: up-crossings of each level, samples below each
//! level, local maxima, the largest value, and the third and fourth central moments
//! about a given (theoretical) mean — one pass, no allocation per sample.

/// What one record of one channel keeps ([`count`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordCrossings {
    /// Samples counted.
    pub samples: u64,
    /// Up-crossings of each level: pairs x_k < u ≤ x_{k+1}.
    pub up_crossings: Vec<u64>,
    /// Samples below each level: x_k < u.
    pub below: Vec<u64>,
    /// Local maxima x_{k−1} < x_k > x_{k+1}.
    pub maxima: u64,
    /// The largest value (NaN for no sample).
    pub largest: f64,
    /// Mean of ((x − μ)/s)³ about the given mean μ in units of the given scale s
    /// (NaN for no sample).
    pub central_m3: f64,
    /// Mean of ((x − μ)/s)⁴ (NaN for no sample).
    pub central_m4: f64,
}

/// Count the crossings of `levels` (ascending, in the record's units) by `x`, with the
/// moments about `mean` in units of `scale` (> 0; so that they neither underflow nor
/// overflow whatever the record's unit). Per sample: the number of levels ≤ x, walked
/// from the previous sample's, and a difference array for the up-crossings (levels in
/// (x_k, x_{k+1}] are crossed upwards); the counts are formed once at the end. (A NaN
/// sample, which completed runs and checked records never hold, keeps the previous
/// sample's rank.)
pub fn count(x: &[f64], levels: &[f64], mean: f64, scale: f64) -> RecordCrossings {
    let inv = 1.0 / scale;
    let nl = levels.len();
    // rank[j]: samples with exactly j levels ≤ x; diff: the up-crossing difference array.
    let mut rank = vec![0u64; nl + 1];
    let mut diff = vec![0i64; nl + 1];
    let (mut m3, mut m4) = (0.0, 0.0);
    let mut largest = f64::NEG_INFINITY;
    let mut maxima = 0u64;
    let mut prev_rank = usize::MAX;
    // j: the levels ≤ the sample, walked from the previous sample's (a sampled gust
    // moves by a fraction of a level step between samples: one or two comparisons).
    let mut j = 0usize;
    let (mut x1, mut x2) = (f64::NAN, f64::NAN);
    for &v in x {
        while j < nl && levels[j] <= v {
            j += 1;
        }
        while j > 0 && levels[j - 1] > v {
            j -= 1;
        }
        rank[j] += 1;
        if prev_rank < j {
            diff[prev_rank] += 1;
            diff[j] -= 1;
        }
        prev_rank = j;
        let d = (v - mean) * inv;
        let d2 = d * d;
        m3 += d2 * d;
        m4 += d2 * d2;
        largest = largest.max(v);
        if x2 < x1 && x1 > v {
            maxima += 1;
        }
        (x2, x1) = (x1, v);
    }
    let mut up_crossings = Vec::with_capacity(nl);
    let mut below = Vec::with_capacity(nl);
    let (mut run_up, mut run_below) = (0i64, 0u64);
    for j in 0..nl {
        run_up += diff[j];
        run_below += rank[j];
        up_crossings.push(run_up as u64);
        below.push(run_below);
    }
    let n = x.len() as f64;
    let (m3, m4, largest) = if x.is_empty() {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (m3 / n, m4 / n, largest)
    };
    RecordCrossings {
        samples: x.len() as u64,
        up_crossings,
        below,
        maxima,
        largest,
        central_m3: m3,
        central_m4: m4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counts against a direct count of the definitions, with ties on levels.
    #[test]
    fn theory_val_count_equals_definitions() {
        let x = [0.0, 1.0, -1.0, 2.0, 2.0, 0.5, 3.0, -2.0, 1.0, 0.9];
        let levels = [-1.0, 0.0, 1.0, 2.5];
        let c = count(&x, &levels, 0.2, 0.5);
        for (j, &u) in levels.iter().enumerate() {
            let up = x.windows(2).filter(|w| w[0] < u && u <= w[1]).count() as u64;
            let below = x.iter().filter(|&&v| v < u).count() as u64;
            assert_eq!(c.up_crossings[j], up, "level {u}");
            assert_eq!(c.below[j], below, "level {u}");
        }
        let maxima = x.windows(3).filter(|w| w[0] < w[1] && w[1] > w[2]).count() as u64;
        assert_eq!(c.maxima, maxima);
        assert_eq!(c.largest, 3.0);
        let m4 = x.iter().map(|v| ((v - 0.2f64) / 0.5).powi(4)).sum::<f64>() / 10.0;
        assert!((c.central_m4 - m4).abs() < 1e-14);
        assert_eq!(c.samples, 10);
    }
}
