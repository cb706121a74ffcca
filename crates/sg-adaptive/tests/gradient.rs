//! The analytic speed gradient equals a finite-difference gradient of the same computable
//! expression: the predicted |ṽ_{n+1}|² as a function of U, |r − (Σ a_i Ĝ(U) − Σ a_i Ĝ(U₀))|²,
//! for every entry of all 15 matrices (the M⁻¹ of U₁₄, U₁₅ included).

use proptest::prelude::*;
use sg_adaptive::N_ADAPTIVE;
use sg_adaptive::regressor::Psi;
use vehicle_dynamics::{Matrix6, Vector6};

fn vec6() -> impl Strategy<Value = Vector6> {
    prop::array::uniform6(-1.0..1.0f64).prop_map(Vector6::from)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn analytic_gradient_matches_central_differences(
        psi in prop::collection::vec(vec6(), N_ADAPTIVE),
        r in vec6(),
        u_seed in prop::collection::vec(-1.0..1.0f64, N_ADAPTIVE * 36),
        mdiag in prop::array::uniform6(0.5..30.0f64),
        off in -0.2..0.2f64,
    ) {
        let psi = Psi(core::array::from_fn(|k| psi[k]));
        let mut m = Matrix6::from_diagonal(&Vector6::from(mdiag));
        m[(0, 4)] = off; m[(4, 0)] = off;
        let m_inv = m.try_inverse().expect("diagonally dominant");
        let u0: [Matrix6; N_ADAPTIVE] = core::array::from_fn(|k| Matrix6::from_fn(|i, j| u_seed[36 * k + 6 * i + j]));
        let base = psi.weighted_estimate(&u0, &m_inv);
        let f = |u: &[Matrix6; N_ADAPTIVE]| (r - (psi.weighted_estimate(u, &m_inv) - base)).norm_squared();
        let grad = psi.gradient(&r, &m_inv);
        let eps = 1e-6;
        for k in 0..N_ADAPTIVE {
            for i in 0..6 {
                for j in 0..6 {
                    let mut up = u0;
                    up[k][(i, j)] += eps;
                    let mut dn = u0;
                    dn[k][(i, j)] -= eps;
                    let fd = (f(&up) - f(&dn)) / (2.0 * eps);
                    let an = grad[k][(i, j)];
                    prop_assert!((fd - an).abs() <= 1e-7 * (1.0 + an.abs()), "U{} ({i},{j}): fd {fd} vs analytic {an}", k + 1);
                }
            }
        }
    }
}
