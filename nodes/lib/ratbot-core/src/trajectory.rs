//! The foot path of one leg over its cycle: a leaf that the gait and the robot file's
//! checks both use (it depends on nothing else in the crate).

/// A foot's offset from its neutral point and its height, at leg cycle position `u`
/// in `[0, 1)` (stance on `[0, 1/2)`, swing on `[1/2, 1)`).
pub fn foot_trajectory(stride_length: f64, foot_lift: f64, u: f64) -> (f64, f64) {
    let half = stride_length / 2.0;
    if u < 0.5 {
        let s = u / 0.5;
        (half - stride_length * s, 0.0)
    } else {
        let s = (u - 0.5) / 0.5;
        let pi_s = std::f64::consts::PI * s;
        (
            -half + stride_length * (1.0 - pi_s.cos()) / 2.0,
            foot_lift * pi_s.sin(),
        )
    }
}
