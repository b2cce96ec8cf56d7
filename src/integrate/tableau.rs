//! Butcher tableaux as exact rationals, with their sources.

/// An explicit Runge–Kutta tableau with `S` stages and an optional embedded pair.
#[derive(Debug, Clone, Copy)]
pub struct Tableau<const S: usize> {
    /// Nodes c_i.
    pub c: [f64; S],
    /// Stage coefficients a_ij (strictly lower triangular).
    pub a: [[f64; S]; S],
    /// Weights of the propagated solution.
    pub b: [f64; S],
    /// Error weights e_i = b_i − b̂_i of the embedded estimate (zero for fixed-step methods).
    pub e: [f64; S],
    /// Order of the propagated solution.
    pub order: u32,
    /// Order of the error estimate (the lower order of the pair), used in h ∝ err^(−1/(q+1)).
    pub err_order: u32,
    /// First Same As Last: stage S is f at the new point.
    pub fsal: bool,
}

const fn sub<const S: usize>(b: [f64; S], bh: [f64; S]) -> [f64; S] {
    let mut e = [0.0; S];
    let mut i = 0;
    while i < S {
        e[i] = b[i] - bh[i];
        i += 1;
    }
    e
}

/// Forward Euler.
pub const EULER: Tableau<1> = Tableau {
    c: [0.0],
    a: [[0.0]],
    b: [1.0],
    e: [0.0],
    order: 1,
    err_order: 0,
    fsal: false,
};

/// Classical fourth-order Runge–Kutta (Kutta 1901; Hairer, Nørsett & Wanner,
/// *Solving ODEs I*, Table II.1.2, left).
pub const RK4: Tableau<4> = Tableau {
    c: [0.0, 1.0 / 2.0, 1.0 / 2.0, 1.0],
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [1.0 / 2.0, 0.0, 0.0, 0.0],
        [0.0, 1.0 / 2.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    e: [0.0; 4],
    order: 4,
    err_order: 0,
    fsal: false,
};

/// Bogacki–Shampine 3(2), FSAL (P. Bogacki, L.F. Shampine, "A 3(2) pair of Runge–Kutta
/// formulas", Appl. Math. Lett. 2(4):321–325, 1989). Propagates the third-order solution.
pub const BS23: Tableau<4> = Tableau {
    c: [0.0, 1.0 / 2.0, 3.0 / 4.0, 1.0],
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [1.0 / 2.0, 0.0, 0.0, 0.0],
        [0.0, 3.0 / 4.0, 0.0, 0.0],
        [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    ],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    e: sub(
        [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
        [7.0 / 24.0, 1.0 / 4.0, 1.0 / 3.0, 1.0 / 8.0],
    ),
    order: 3,
    err_order: 2,
    fsal: true,
};

/// Dormand–Prince 5(4), FSAL (J.R. Dormand, P.J. Prince, "A family of embedded
/// Runge–Kutta formulae", J. Comput. Appl. Math. 6:19–26, 1980; HNW I Table II.5.2).
/// Propagates the fifth-order solution (local extrapolation), as MATLAB's ode45.
pub const DOPRI5: Tableau<7> = Tableau {
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
    ],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: sub(
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
        [
            5179.0 / 57600.0,
            0.0,
            7571.0 / 16695.0,
            393.0 / 640.0,
            -92097.0 / 339200.0,
            187.0 / 2100.0,
            1.0 / 40.0,
        ],
    ),
    order: 5,
    err_order: 4,
    fsal: true,
};

/// Runge–Kutta–Fehlberg 4(5) (E. Fehlberg, "Low-order classical Runge–Kutta formulas
/// with stepsize control", NASA TR R-315, 1969, Table III), the pair of the historical
/// Simulink RK45. Propagates the fourth-order solution as Fehlberg intended.
pub const RKF45: Tableau<6> = Tableau {
    c: [0.0, 1.0 / 4.0, 3.0 / 8.0, 12.0 / 13.0, 1.0, 1.0 / 2.0],
    a: [
        [0.0; 6],
        [1.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 32.0, 9.0 / 32.0, 0.0, 0.0, 0.0, 0.0],
        [
            1932.0 / 2197.0,
            -7200.0 / 2197.0,
            7296.0 / 2197.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            439.0 / 216.0,
            -8.0,
            3680.0 / 513.0,
            -845.0 / 4104.0,
            0.0,
            0.0,
        ],
        [
            -8.0 / 27.0,
            2.0,
            -3544.0 / 2565.0,
            1859.0 / 4104.0,
            -11.0 / 40.0,
            0.0,
        ],
    ],
    b: [
        25.0 / 216.0,
        0.0,
        1408.0 / 2565.0,
        2197.0 / 4104.0,
        -1.0 / 5.0,
        0.0,
    ],
    e: sub(
        [
            25.0 / 216.0,
            0.0,
            1408.0 / 2565.0,
            2197.0 / 4104.0,
            -1.0 / 5.0,
            0.0,
        ],
        [
            16.0 / 135.0,
            0.0,
            6656.0 / 12825.0,
            28561.0 / 56430.0,
            -9.0 / 50.0,
            2.0 / 55.0,
        ],
    ),
    order: 4,
    err_order: 4,
    fsal: false,
};

/// A tableau as a type: code generic over it (the stages a system computes itself,
/// through the crate's `FixedStages` and `EmbeddedStages`) sees the coefficients as
/// constants, so its loops unroll and the zero coefficients drop out at compile time.
pub trait ConstTableau<const S: usize> {
    /// The tableau.
    const TAB: Tableau<S>;
}

macro_rules! tableau_type {
    ($(#[$doc:meta])* $name:ident, $s:literal, $tab:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $name;
        impl ConstTableau<$s> for $name {
            const TAB: Tableau<$s> = $tab;
        }
    };
}

tableau_type!(
    /// [`EULER`] as a type.
    EulerTab, 1, EULER
);
tableau_type!(
    /// [`RK4`] as a type.
    Rk4Tab, 4, RK4
);
tableau_type!(
    /// [`BS23`] as a type.
    Bs23Tab, 4, BS23
);
tableau_type!(
    /// [`DOPRI5`] as a type.
    Dopri5Tab, 7, DOPRI5
);
tableau_type!(
    /// [`RKF45`] as a type.
    Rkf45Tab, 6, RKF45
);

#[cfg(test)]
mod tests {
    use super::*;

    fn check<const S: usize>(t: &Tableau<S>) {
        // Row sums equal c (consistency), weights sum to 1, error weights sum to 0.
        for i in 0..S {
            let s: f64 = t.a[i].iter().sum();
            assert!((s - t.c[i]).abs() < 1e-14, "row {i}");
        }
        assert!((t.b.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(t.e.iter().sum::<f64>().abs() < 1e-14);
        // Second and third order conditions: Σ b c = 1/2, Σ b c² = 1/3.
        let bc: f64 = (0..S).map(|i| t.b[i] * t.c[i]).sum();
        assert!((bc - 0.5).abs() < 1e-14 || t.order < 2);
        let bc2: f64 = (0..S).map(|i| t.b[i] * t.c[i] * t.c[i]).sum();
        assert!((bc2 - 1.0 / 3.0).abs() < 1e-14 || t.order < 3);
        if t.fsal {
            assert_eq!(t.a[S - 1], {
                let mut b = t.b;
                b[S - 1] = 0.0;
                b
            });
        }
    }

    #[test]
    fn tableaux_satisfy_order_conditions() {
        check(&EULER);
        check(&RK4);
        check(&BS23);
        check(&DOPRI5);
        check(&RKF45);
    }
}
