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

    /// A rooted tree: the subtrees of its root (a leaf has none).
    #[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
    struct Tree(Vec<Tree>);

    impl Tree {
        fn order(&self) -> usize {
            1 + self.0.iter().map(Tree::order).sum::<usize>()
        }
        /// γ(t) = |t| Π γ(t_k): the order condition is b·Φ(t) = 1/γ(t).
        fn density(&self) -> f64 {
            self.order() as f64 * self.0.iter().map(Tree::density).product::<f64>()
        }
        /// Φ(t)_i = Π_k (A Φ(t_k))_i, the stage vector of the elementary weight.
        fn stage_weights<const S: usize>(&self, a: &[[f64; S]; S]) -> [f64; S] {
            let mut g = [1.0; S];
            for sub in &self.0 {
                let h = sub.stage_weights(a);
                for i in 0..S {
                    g[i] *= (0..S).map(|j| a[i][j] * h[j]).sum::<f64>();
                }
            }
            g
        }
    }

    /// Every rooted tree of order n (each once: subtrees as a sorted multiset).
    fn trees(n: usize) -> Vec<Tree> {
        fn multisets(left: usize, max: Option<&Tree>, pool: &[Vec<Tree>]) -> Vec<Vec<Tree>> {
            if left == 0 {
                return vec![vec![]];
            }
            let mut out = vec![];
            for k in 1..=left {
                for t in &pool[k] {
                    if max.is_some_and(|m| t > m) {
                        continue;
                    }
                    for mut rest in multisets(left - k, Some(t), pool) {
                        rest.insert(0, t.clone());
                        out.push(rest);
                    }
                }
            }
            out
        }
        let mut pool: Vec<Vec<Tree>> = vec![vec![]];
        for m in 1..=n {
            let ts = multisets(m - 1, None, &pool)
                .into_iter()
                .map(Tree)
                .collect();
            pool.push(ts);
        }
        pool.swap_remove(n)
    }

    /// The largest q such that weights `b` satisfy every order condition of order ≤ q
    /// (to `tol`), up to 6.
    fn order_of<const S: usize>(a: &[[f64; S]; S], b: &[f64; S], tol: f64) -> usize {
        for n in 1..=6 {
            for t in trees(n) {
                let g = t.stage_weights(a);
                let phi: f64 = (0..S).map(|i| b[i] * g[i]).sum();
                if (phi - 1.0 / t.density()).abs() > tol {
                    return n - 1;
                }
            }
        }
        6
    }

    /// Butcher's count of rooted trees, hence of order conditions: 1, 1, 2, 4, 9, 20 of
    /// orders 1 … 6 (8 conditions to order 4, 17 to order 5; Butcher, Numerical Methods
    /// for ODEs, 2016, Table 300(I); HNW I Table II.2.2).
    #[test]
    fn rooted_trees_are_butchers() {
        let counts: Vec<usize> = (1..=6).map(|n| trees(n).len()).collect();
        assert_eq!(counts, [1, 1, 2, 4, 9, 20]);
        // γ of the tall tree of order 5 is 5!, of the bushy one 5.
        let densities: Vec<f64> = trees(5).iter().map(Tree::density).collect();
        assert!(densities.contains(&120.0) && densities.contains(&5.0));
    }

    /// Every tableau satisfies all the order conditions (rooted trees) of its stated
    /// order and not all of the next one (so the order is exact), and its embedded
    /// weights b̂ = b − e those of the pair's other order: BS23 b̂ 2, DOPRI5 b̂ 4, RKF45 b̂
    /// 5 (Fehlberg propagates the 4th-order solution). Tolerance 1e-13: the f64 roundings
    /// of the rational coefficients (1e-16 each) through sums of at most S⁴ products.
    /// Defects tried: DOPRI5's a[5][3] + 1e-7 with a[5][0] − 1e-7 (row sum kept, so the
    /// consistency check passes) — order of b found 2, not 5: FAIL; a[5][3] alone changed
    /// in its 8th digit — the row-sum check: FAIL.
    #[test]
    fn tableaux_satisfy_order_conditions() {
        check(&EULER);
        check(&RK4);
        check(&BS23);
        check(&DOPRI5);
        check(&RKF45);
        let tol = 1e-13;
        let (bs, dp, rkf) = (
            sub(BS23.b, BS23.e),
            sub(DOPRI5.b, DOPRI5.e),
            sub(RKF45.b, RKF45.e),
        );
        let got = [
            (order_of(&EULER.a, &EULER.b, tol), None),
            (order_of(&RK4.a, &RK4.b, tol), None),
            (
                order_of(&BS23.a, &BS23.b, tol),
                Some(order_of(&BS23.a, &bs, tol)),
            ),
            (
                order_of(&DOPRI5.a, &DOPRI5.b, tol),
                Some(order_of(&DOPRI5.a, &dp, tol)),
            ),
            (
                order_of(&RKF45.a, &RKF45.b, tol),
                Some(order_of(&RKF45.a, &rkf, tol)),
            ),
        ];
        let stated = [
            (EULER.order, None),
            (RK4.order, None),
            (BS23.order, Some(BS23.err_order)),
            (DOPRI5.order, Some(DOPRI5.err_order)),
            (RKF45.order, Some(5)),
        ];
        for (i, (g, s)) in got.iter().zip(stated).enumerate() {
            assert_eq!(g.0, s.0 as usize, "tableau {i}: order of b");
            assert_eq!(g.1, s.1.map(|o| o as usize), "tableau {i}: order of b̂");
        }
    }
}
