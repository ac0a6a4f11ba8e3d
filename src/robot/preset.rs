//! Built-in robot descriptions.

use super::model::{Base, Joint, Robot};

/// The KUKA KR-15/2 with the DH parameters of the paper's Table 1 (all joints
/// DH, unit gains, no offsets) and the EE reference point of its simulated
/// experiment: 0.2 m along z₆ of frame 6.
pub fn kr15_2() -> Robot {
    let deg = std::f64::consts::PI / 180.0;
    Robot {
        name: "KUKA KR-15/2".to_string(),
        joints: vec![
            Joint::dh(90.0 * deg, 0.300, 0.675),
            Joint::dh(0.0, 0.650, 0.0),
            Joint::dh(90.0 * deg, 0.155, 0.0),
            Joint::dh(-90.0 * deg, 0.0, 0.600),
            Joint::dh(90.0 * deg, 0.0, 0.0),
            Joint::dh(0.0, 0.0, 0.140),
        ],
        base: Base::identity(),
        tool_m: [0.0, 0.0, 0.2],
    }
}

/// Names of the built-in robots, for `--robot` arguments.
pub const PRESETS: &[&str] = &["kr15-2"];

/// A built-in robot by name.
pub fn by_name(name: &str) -> Option<Robot> {
    match name {
        "kr15-2" | "kr15/2" | "KR-15/2" => Some(kr15_2()),
        _ => None,
    }
}
