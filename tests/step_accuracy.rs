//! The default step keeps the finish-time error at or below 1e-6 s over the Table 2 box.

use trainsweep::sim::study::{box_designs, finish_errors, finish_times};
use trainsweep::{Params, DEFAULT_DT_S};

#[test]
fn the_default_step_keeps_the_worst_finish_time_error_below_a_microsecond() {
    let p = Params::default();
    // The 64 corners and 400 interior points, each with all seven materials: 3 248 designs.
    let designs = box_designs(&p, 400);
    let reference = finish_times(&p, &designs, 1e-4);
    let errors = finish_errors(&p, &designs, &reference, DEFAULT_DT_S);
    assert!(
        errors.len() > 1000,
        "enough designs finish: {}",
        errors.len()
    );
    let worst = errors.iter().copied().fold(0.0, f64::max);
    assert!(
        worst <= 1e-6,
        "worst finish-time error {worst:e} s at dt = {DEFAULT_DT_S}"
    );
}
