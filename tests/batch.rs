//! The lane-interleaved batch kernel agrees with the scalar reference on every design.

use proptest::prelude::*;
use trainsweep::sim::study::box_designs;
use trainsweep::{
    evaluate, evaluate_many, Design, Evaluation, Material, Params, Placement, SimOptions,
};

fn check_agreement(p: &Params, designs: &[Design], opts: &SimOptions) {
    let mut out = vec![evaluate(p, &Design::TABLE4, opts); designs.len()];
    evaluate_many(p, designs, opts, &mut out);
    for (d, batch) in designs.iter().zip(&out) {
        let scalar: Evaluation = evaluate(p, d, opts);
        // Bit-identical is the design; 1e-12 s is the promise.
        let (a, b) = (scalar.outcome, batch.outcome);
        assert_eq!(a.status, b.status, "{d:?}");
        match (a.t_finish_s, b.t_finish_s) {
            (Some(x), Some(y)) => assert!((x - y).abs() <= 1e-12, "{x} vs {y} for {d:?}"),
            (x, y) => assert_eq!(x, y, "{d:?}"),
        }
        assert_eq!(&scalar, batch, "every field agrees for {d:?}");
    }
}

#[test]
fn the_batch_kernel_matches_the_scalar_kernel_over_the_whole_box() {
    let p = Params::default();
    let designs = box_designs(&p, 700);
    check_agreement(&p, &designs, &SimOptions::default());
    check_agreement(&p, &designs[..500], &SimOptions::with_dt(0.02));
}

#[test]
fn the_batch_kernel_handles_batches_shorter_than_its_lanes_and_empty_ones() {
    let p = Params::default();
    check_agreement(&p, &[], &SimOptions::default());
    check_agreement(&p, &[Design::TABLE4], &SimOptions::default());
    check_agreement(&p, &box_designs(&p, 0)[..5], &SimOptions::default());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn the_batch_kernel_matches_the_scalar_kernel_on_random_batches(
        raw in prop::collection::vec(
            (prop::array::uniform6(0.0f64..1.0), 0..7usize, any::<bool>()), 0..40),
        stretch in 0.5f64..2.0,
    ) {
        // Designs in and beyond the Table 2 box (stretch widens it), mixed materials and placements.
        let p = Params::default();
        let designs: Vec<Design> = raw
            .iter()
            .map(|(u, m, under)| {
                let mut x = [0.0; 6];
                for (k, var) in trainsweep::Var::ALL.into_iter().enumerate() {
                    let r = p.bounds.get(var);
                    x[k] = (r.lo + u[k] * r.width()) * stretch;
                }
                let placement = if *under { Placement::Underneath } else { Placement::Behind };
                Design::from_array(x, Material::ALL[*m], placement)
            })
            .collect();
        check_agreement(&p, &designs, &SimOptions::default());
    }
}

/// Every path this CPU has against the scalar kernel on `designs`, bit for bit on every field.
fn check_every_path(p: &Params, designs: &[Design], opts: &SimOptions, what: &str) {
    use trainsweep::{evaluate_many_with, KernelPath};
    let scalar: Vec<Evaluation> = designs.iter().map(|d| evaluate(p, d, opts)).collect();
    for path in KernelPath::available() {
        let mut out = vec![scalar[0]; designs.len()];
        evaluate_many_with(path, p, designs, opts, &mut out);
        for (i, (a, b)) in scalar.iter().zip(&out).enumerate() {
            // Bit for bit: the shortest round-trip text tells -0 from +0 (== does not), and
            // NaN from NaN.
            if format!("{a:?}") != format!("{b:?}") {
                panic!(
                    "{what}, path {path}, design {i}: {:?}\n{a:?}\n{b:?}",
                    designs[i]
                );
            }
        }
    }
}

#[test]
fn every_kernel_path_this_cpu_has_matches_the_scalar_kernel_bit_for_bit_on_a_hundred_thousand_designs(
) {
    use trainsweep::{Constraint, KernelPath, Status};
    let p = Params::default();
    // The box's 64 corners and 7 200 Halton points, all seven materials, both placements:
    // 101 696 designs.
    let mut designs = box_designs(&p, 7200);
    let under: Vec<Design> = designs
        .iter()
        .map(|d| Design {
            placement: Placement::Underneath,
            ..*d
        })
        .collect();
    designs.extend(under);
    assert!(designs.len() >= 100_000);
    // Beyond the box as well: no-starts, stalls, absurd sizes and non-finite numbers.
    let lhs = box_designs(&p, 60);
    for (k, d) in lhs.iter().enumerate() {
        let mut x = d.to_array();
        x[k % 6] *= [0.01, 3.0, 40.0, 1e6][k % 4];
        designs.push(Design::from_array(x, d.material, d.placement));
    }
    let paths = KernelPath::available();
    assert!(paths.contains(&KernelPath::Portable));
    #[cfg(target_arch = "x86_64")]
    assert!(paths.contains(&KernelPath::Sse2));
    check_every_path(&p, &designs, &SimOptions::default(), "dt 0.006");
    check_every_path(
        &p,
        &designs[..20_000],
        &SimOptions::with_dt(0.02),
        "dt 0.02",
    );
    // The mix covers every outcome the kernel has, so every branch was compared.
    let e: Vec<Evaluation> = designs
        .iter()
        .map(|d| evaluate(&p, d, &SimOptions::default()))
        .collect();
    for status in [Status::Ok, Status::NoStart, Status::Stall] {
        assert!(e.iter().any(|e| e.outcome.status == status), "{status}");
    }
    assert!(e.iter().any(|e| e.feasible()));
    assert!(e
        .iter()
        .any(|e| e.violations.contains(Constraint::WheelSlip)));
    if std::env::var_os(trainsweep::KERNEL_ENV).is_none() {
        assert_eq!(KernelPath::best(), *paths.last().unwrap());
    }
}

#[test]
fn every_kernel_path_agrees_when_the_finish_line_lies_inside_the_thrust_stage() {
    // A finish line before L_a sends the end of thrust back through the scalar event code
    // (the batch kernel's fallback from its vector cut); with the default line it never does.
    for finish in [0.4, 1.0, 2.5] {
        let p = Params {
            finish_line_m: finish,
            ..Params::default()
        };
        let designs = box_designs(&p, 300);
        let opts = SimOptions::default();
        let scalar: Vec<Evaluation> = designs.iter().map(|d| evaluate(&p, d, &opts)).collect();
        let inside = scalar
            .iter()
            .filter(|e| e.derived.thrust_length_m > finish && e.outcome.t_thrust_end_s.is_some())
            .count();
        assert!(
            inside > 100,
            "finish {finish}: {inside} designs finish during thrust"
        );
        check_every_path(&p, &designs, &opts, &format!("finish {finish}"));
    }
}

#[test]
fn the_batch_kernel_with_given_derived_quantities_matches_the_scalar_kernel() {
    use trainsweep::sim::evaluate_many_derived;
    use trainsweep::{evaluate_derived, Derived};
    let p = Params::default();
    let opts = SimOptions::default();
    let designs = box_designs(&p, 300);
    // Trains of real parts: heavier or lighter tubes, thicker walls, longer pistons.
    let derived: Vec<Derived> = designs
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let mut dv = Derived::new(&p, d);
            let f = 0.9 + 0.02 * (i % 11) as f64;
            dv.mass_kg *= f;
            dv.inner_radius_m *= 0.98 + 0.002 * (i % 7) as f64;
            dv.tank_volume_m3 *= f.sqrt();
            dv.piston_length_m *= 1.05;
            dv
        })
        .collect();
    let mut out = vec![evaluate(&p, &Design::TABLE4, &opts); designs.len()];
    evaluate_many_derived(&p, &designs, &derived, &opts, &mut out);
    for ((d, dv), batch) in designs.iter().zip(&derived).zip(&out) {
        assert_eq!(&evaluate_derived(&p, d, *dv, &opts), batch, "{d:?}");
    }
    // Not the model's own derived quantities: some results differ from plain evaluate.
    let plain: Vec<Evaluation> = designs.iter().map(|d| evaluate(&p, d, &opts)).collect();
    assert!(plain.iter().zip(&out).any(|(a, b)| a.outcome != b.outcome));
}
