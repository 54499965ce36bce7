//! The default look-up table of the hybrid magnet (generated from the magnetic equivalent
//! circuit with the defaults of the default design).

use std::time::Instant;

use maglev_plant::{
    magnet::default_table, magnet::CircuitParameters, magnet::MagnetInput, magnet::MagnetModel,
};

#[test]
fn default_table_is_finite_and_lift_grows_with_current_linkage() {
    let start = Instant::now();
    let table = default_table();
    eprintln!("default_table(): {:.1} ms", start.elapsed().as_secs_f64() * 1e3);
    let (theta, delta) = (table.theta(), table.delta());
    assert_eq!((theta.len(), delta.len()), (101, 56));
    assert!(table.force().iter().chain(table.flux_linkage()).all(|x| x.is_finite()));
    assert!(table.force().iter().all(|&f| f >= 0.0));

    // F ~ V_g^2 is even in the net MMF theta + theta_pm: it grows with theta wherever the PM's
    // flux is not reversed (theta > -theta_pm = -3274 A) and shrinks below.
    let theta_pm = CircuitParameters::default().magnet_mmf();
    for (j, d) in delta.iter().enumerate() {
        for i in 0..theta.len() - 1 {
            let (f0, f1) = (table.node(i, j).0, table.node(i + 1, j).0);
            if theta[i] >= -theta_pm {
                assert!(f1 > f0, "F must grow with theta at delta = {d}, theta = {}", theta[i]);
            } else if theta[i + 1] <= -theta_pm {
                assert!(f1 < f0, "reverse flux at theta = {}", theta[i]);
            }
        }
    }

    // The interpolant: dF/dtheta > 0 above the reversal, dpsi/dtheta > 0 everywhere (the
    // inductance that eq. 3 divides by), F decreasing with the gap for positive net MMF.
    let m = table.model();
    for k in 0..=400 {
        let t = theta[0] + (theta[100] - theta[0]) * k as f64 / 400.0;
        for l in 0..=110 {
            let d = delta[0] + (delta[55] - delta[0]) * l as f64 / 110.0;
            let o = m
                .evaluate(MagnetInput { current_linkage: t, air_gap: d, lateral_offset: 0.0 })
                .unwrap();
            assert!(o.lift_force.is_finite() && o.flux_linkage.is_finite());
            assert!(o.dflux_dcurrent_linkage > 0.0, "dpsi/dtheta at ({t}, {d})");
            if t > -theta_pm + 100.0 {
                assert!(o.dforce_dcurrent_linkage > 0.0, "dF/dtheta at ({t}, {d})");
                assert!(o.dforce_dair_gap < 0.0, "dF/ddelta at ({t}, {d})");
                assert!(o.dflux_dair_gap < 0.0, "dpsi/ddelta at ({t}, {d})");
            }
        }
    }

    // The operating point: no current at 2.5 mm carries about a quarter of the 80 kg vehicle.
    let o = m
        .evaluate(MagnetInput { current_linkage: 0.0, air_gap: 2.5e-3, lateral_offset: 0.0 })
        .unwrap();
    let target = 80.0 * 9.81 / 4.0;
    eprintln!(
        "default table at theta = 0, delta = 2.5 mm: F = {:.2} N, dF/dtheta = {:.4} N/A, \
         dF/ddelta = {:.1} N/mm, psi = {:.4} Wb, dpsi/dtheta = {:.3e} Wb/A, \
         dpsi/ddelta = {:.2} Wb/m",
        o.lift_force,
        o.dforce_dcurrent_linkage,
        o.dforce_dair_gap * 1e-3,
        o.flux_linkage,
        o.dflux_dcurrent_linkage,
        o.dflux_dair_gap
    );
    assert!((o.lift_force / target - 1.0).abs() < 0.15);
}
