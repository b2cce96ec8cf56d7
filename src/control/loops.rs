//! The classic loops by name, each expanded into the general form
//! ẋc = A xc + B e, uc = C xc + D e (one [`Block`] per loop), and the general form
//! checked for its sizes and names.
//!
//! Every error channel of a classic loop is e = r − Δy (r a deviation from the trim;
//! zero for the rate channels). With positive gains each loop stabilises the Beaver:
//! Cm_δe, Cl_δa and Cn_δr are all negative (FDC's data, `model::params`), so a positive
//! error (the aircraft below its reference) asks for a negative deflection.

use super::spec::{Feedback, LoopSpec, Reference};
use super::{fault, ACTUATED, MEASURABLE};
use crate::error::{ControllerFault, Result};
use nalgebra::DMatrix;

/// One loop in the general form: what it measures, what it drives, its matrices.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Block {
    /// Measured states (indices into the FDC state vector), each with its feedback and
    /// reference.
    pub(super) measured: Vec<(usize, Feedback, Reference)>,
    /// Driven inputs (indices into the FDC input vector).
    pub(super) inputs: Vec<usize>,
    pub(super) a: DMatrix<f64>,
    pub(super) b: DMatrix<f64>,
    pub(super) c: DMatrix<f64>,
    pub(super) d: DMatrix<f64>,
}

fn state(name: &str) -> Result<usize> {
    MEASURABLE.iter().position(|s| *s == name).ok_or_else(|| {
        fault(ControllerFault::UnknownChannel {
            name: name.into(),
            expected: &MEASURABLE,
        })
    })
}

/// The index of a drivable input.
pub(super) fn input(name: &str) -> Result<usize> {
    ACTUATED.iter().position(|s| *s == name).ok_or_else(|| {
        fault(ControllerFault::UnknownInput {
            name: name.into(),
            expected: &ACTUATED,
        })
    })
}

fn mat(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

/// Error channels e = r − Δy of `names`, the first with reference `r0`.
fn errors(names: &[&str], r0: Reference) -> Vec<(usize, Feedback, Reference)> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let r = if i == 0 { r0 } else { Reference::Constant(0.0) };
            let ix = MEASURABLE
                .iter()
                .position(|s| s == n)
                .expect("a state name");
            (ix, Feedback::Error, r)
        })
        .collect()
}

/// An attitude loop with an optional outer loop: channels [outer?, attitude, rate];
/// attitude command = k_o e_o + k_io ∫e_o (outer), e_att = command + e_att0;
/// u = −k_att e_att − k_rate e_rate − k_i ∫e_att. States: ∫e_o (if k_io ≠ 0), then
/// ∫e_att (if k_i ≠ 0).
#[allow(clippy::too_many_arguments)]
fn attitude(
    channels: &[&str],
    r0: Reference,
    input: usize,
    outer: Option<(f64, f64)>,
    k_att: f64,
    k_rate: f64,
    k_i: f64,
) -> Block {
    let m = channels.len();
    let has_outer = outer.is_some();
    let (k_o, k_io) = outer.unwrap_or((0.0, 0.0));
    // e_att as a row over [x_o?, e]: k_o e_o + k_io x_o + e_att0.
    let n_o = usize::from(has_outer && k_io != 0.0);
    let n_i = usize::from(k_i != 0.0);
    let n = n_o + n_i;
    let (mut a, mut b) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
    let (mut c, mut d) = (DMatrix::zeros(1, n), DMatrix::zeros(1, m));
    let att = usize::from(has_outer); // column of e_att0 in e
                                      // e_att = ex · x + ee · e
    let mut ex = vec![0.0; n];
    let mut ee = vec![0.0; m];
    ee[att] = 1.0;
    if has_outer {
        ee[0] = k_o;
        if n_o == 1 {
            ex[0] = k_io;
            b[(0, 0)] = 1.0; // ẋ_o = e_o
        }
    }
    if n_i == 1 {
        let r = n_o;
        for j in 0..n {
            a[(r, j)] = ex[j];
        }
        for j in 0..m {
            b[(r, j)] = ee[j];
        }
        c[(0, r)] = -k_i;
    }
    for j in 0..n {
        c[(0, j)] += -k_att * ex[j];
    }
    for j in 0..m {
        d[(0, j)] = -k_att * ee[j];
    }
    d[(0, m - 1)] += -k_rate;
    Block {
        measured: errors(channels, r0),
        inputs: vec![input],
        a,
        b,
        c,
        d,
    }
}

/// The general form of one loop (sizes and names checked).
pub(super) fn expand(l: &LoopSpec) -> Result<Block> {
    use crate::model::state::iu;
    Ok(match l {
        LoopSpec::StateSpace {
            measured,
            inputs,
            feedback,
            a,
            b,
            c,
            d,
            reference,
        } => general(measured, inputs, *feedback, [a, b, c, d], reference)?,
        LoopSpec::PitchHold {
            k_theta,
            k_q,
            k_i_theta,
            theta_ref,
        } => attitude(
            &["theta_rad", "q_radps"],
            *theta_ref,
            iu::DE,
            None,
            *k_theta,
            *k_q,
            *k_i_theta,
        ),
        LoopSpec::AltitudeHold {
            k_h,
            k_i_h,
            k_theta,
            k_q,
            k_i_theta,
            h_ref,
        } => attitude(
            &["H_m", "theta_rad", "q_radps"],
            *h_ref,
            iu::DE,
            Some((*k_h, *k_i_h)),
            *k_theta,
            *k_q,
            *k_i_theta,
        ),
        LoopSpec::RollHold {
            k_phi,
            k_p,
            k_i_phi,
            phi_ref,
        } => attitude(
            &["phi_rad", "p_radps"],
            *phi_ref,
            iu::DA,
            None,
            *k_phi,
            *k_p,
            *k_i_phi,
        ),
        LoopSpec::HeadingHold {
            k_psi,
            k_phi,
            k_p,
            psi_ref,
        } => attitude(
            &["psi_rad", "phi_rad", "p_radps"],
            *psi_ref,
            iu::DA,
            Some((*k_psi, 0.0)),
            *k_phi,
            *k_p,
            0.0,
        ),
        LoopSpec::YawDamper { k_r, washout_s } => {
            // s/(s + w): ẋ = −w x + e, y = e − w x; δr = −k_r y (e = −Δr).
            let measured = errors(&["r_radps"], Reference::Constant(0.0));
            match washout_s {
                Some(tau) => {
                    positive("washout_s", *tau)?;
                    let w = 1.0 / tau;
                    Block {
                        measured,
                        inputs: vec![iu::DR],
                        a: mat(1, 1, &[-w]),
                        b: mat(1, 1, &[1.0]),
                        c: mat(1, 1, &[k_r * w]),
                        d: mat(1, 1, &[-k_r]),
                    }
                }
                None => Block {
                    measured,
                    inputs: vec![iu::DR],
                    a: DMatrix::zeros(0, 0),
                    b: DMatrix::zeros(0, 1),
                    c: DMatrix::zeros(1, 0),
                    d: mat(1, 1, &[-k_r]),
                },
            }
        }
        LoopSpec::AirspeedHold {
            k_v,
            k_i_v,
            input: name,
            v_ref,
        } => {
            let inp = input(name)?;
            if inp != iu::PZ && inp != iu::N {
                return Err(fault(ControllerFault::Setting {
                    key: "airspeed-hold.input".into(),
                    why: format!("must be pz_inhg or n_rpm, got '{name}'"),
                }));
            }
            let measured = errors(&["V_mps"], *v_ref);
            if *k_i_v != 0.0 {
                Block {
                    measured,
                    inputs: vec![inp],
                    a: mat(1, 1, &[0.0]),
                    b: mat(1, 1, &[1.0]),
                    c: mat(1, 1, &[*k_i_v]),
                    d: mat(1, 1, &[*k_v]),
                }
            } else {
                Block {
                    measured,
                    inputs: vec![inp],
                    a: DMatrix::zeros(0, 0),
                    b: DMatrix::zeros(0, 1),
                    c: DMatrix::zeros(1, 0),
                    d: mat(1, 1, &[*k_v]),
                }
            }
        }
    })
}

fn positive(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(fault(ControllerFault::Setting {
            key: key.into(),
            why: format!("must be > 0, got {v}"),
        }))
    }
}

/// A matrix of `rows` × `cols` from its rows, or the size at fault.
fn sized(name: &'static str, rows: &[Vec<f64>], r: usize, cols: usize) -> Result<DMatrix<f64>> {
    let wrong = |found| {
        fault(ControllerFault::WrongSize {
            matrix: name,
            expected: (r, cols),
            found,
        })
    };
    // A matrix with no columns may be written as no rows at all.
    if cols == 0 && rows.is_empty() {
        return Ok(DMatrix::zeros(r, 0));
    }
    if rows.len() != r {
        return Err(wrong((rows.len(), rows.first().map_or(0, Vec::len))));
    }
    if let Some(bad) = rows.iter().find(|row| row.len() != cols) {
        return Err(wrong((rows.len(), bad.len())));
    }
    let m = DMatrix::from_fn(r, cols, |i, j| rows[i][j]);
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(fault(ControllerFault::Setting {
            key: name.into(),
            why: format!("entries must be finite, got {v}"),
        }));
    }
    Ok(m)
}

fn general(
    measured: &[String],
    inputs: &[String],
    feedback: Feedback,
    [a, b, c, d]: [&Vec<Vec<f64>>; 4],
    reference: &[Reference],
) -> Result<Block> {
    let ix: Vec<usize> = measured.iter().map(|n| state(n)).collect::<Result<_>>()?;
    let inp: Vec<usize> = inputs.iter().map(|n| input(n)).collect::<Result<_>>()?;
    let (n, m, k) = (a.len(), ix.len(), inp.len());
    if !reference.is_empty() && reference.len() != m {
        return Err(fault(ControllerFault::WrongSize {
            matrix: "reference",
            expected: (1, m),
            found: (1, reference.len()),
        }));
    }
    let a = sized("a", a, n, n)?;
    let b = sized("b", b, n, m)?;
    let c = sized("c", c, k, n)?;
    let d = sized("d", d, k, m)?;
    let measured = ix
        .iter()
        .enumerate()
        .map(|(i, &s)| (s, feedback, reference.get(i).copied().unwrap_or_default()))
        .collect();
    Ok(Block {
        measured,
        inputs: inp,
        a,
        b,
        c,
        d,
    })
}
