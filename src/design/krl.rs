//! A KUKA KRL program for a checked plan: `.src` and `.dat`.
//!
//! Per line: `PTP` to the line's start (axis values from the plan's
//! inverse kinematics, in the `.dat` as `E6AXIS`), then one `LIN_REL` per
//! step in base coordinates (the step along the line's axis and, with a
//! yaw swing, the turn about the vertical through the camera point). At
//! every pose, the first included: a pulse on the camera's trigger output,
//! a wait for its frame-stored input (which also stops the advance run, so
//! the pose is reached and still), and one row of `$AXIS_ACT` and
//! `$POS_ACT` written with KUKA.CWRITE's `krl_fwriteln` to the line's log
//! (`<line>_controller.csv`, the controller-log format `run` reads, frame
//! names `frame_0000.png` …). The camera software must name its frames the
//! same way.

use std::fmt::Write as _;

use super::catalogue::LineDesign;
use super::plan::Plan;
use crate::campaign::Axis;
use crate::robot::frame::Frame;

/// The program's name (KRL: letters, digits, `_`; at most 24 characters).
pub fn program_name(plan: &Plan) -> String {
    let mut n: String = plan
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect();
    if !n.starts_with(|c: char| c.is_ascii_alphabetic()) {
        n.insert_str(0, "SE_");
    }
    n.truncate(24);
    n
}

/// A line's start variable in the `.dat`.
fn start_var(line: &LineDesign) -> String {
    let mut v = format!(
        "SE_{}_START",
        line.name.to_ascii_uppercase().replace('-', "_")
    );
    v.truncate(24);
    v
}

/// `v` with `digits` decimals, never `-0.000`.
fn num(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

fn frame_krl(f: &Frame) -> String {
    let [a, b, c] = f.zyx_angles().map(f64::to_degrees);
    let p = f.p * 1e3;
    format!(
        "{{X {},Y {},Z {},A {},B {},C {}}}",
        num(p.x, 4),
        num(p.y, 4),
        num(p.z, 4),
        num(a, 5),
        num(b, 5),
        num(c, 5)
    )
}

/// The relative move of step `k` (frame k−1 → k) of a line: base-frame
/// translation (mm) and turn about the vertical (deg); `k` ≥ 1.
pub fn step_move(line: &LineDesign, k: usize) -> ([f64; 3], f64) {
    let mut d = [0.0; 3];
    d[match line.axis {
        Axis::X => 0,
        Axis::Y => 1,
    }] = line.step_mm;
    d[2] = k
        .checked_sub(1)
        .map_or(0.0, |j| line.raise_mm(k) - line.raise_mm(j));
    // Frame k is at yaw + swing for even k, yaw − swing for odd k.
    let turn = if k % 2 == 1 { -2.0 } else { 2.0 } * line.yaw_swing_deg;
    (d, turn)
}

/// The `.src` and `.dat` texts of a plan whose lines start at `starts`
/// (axis values, rad, one per line).
pub fn program(plan: &Plan, starts: &[Vec<f64>]) -> (String, String) {
    let name = program_name(plan);
    let frames: usize = plan.design.lines.iter().map(|l| l.steps + 1).sum();
    let mut src = String::new();
    let _ = writeln!(src, "&ACCESS RVP\n&REL 1\nDEF {name}( )");
    let _ = writeln!(
        src,
        "  ; straightedge plan `{}`: {} lines, {frames} frames. Generated; the start axes are the\n  ; model's inverse kinematics, every pose checked for ranges, one configuration and clearance.",
        plan.name,
        plan.design.lines.len()
    );
    let _ = writeln!(
        src,
        "  BAS(#INITMOV,0)\n  $TOOL = SE_TOOL\n  $BASE = SE_BASE\n  $VEL.CP = 0.05\n  $APO.CDIS = 0"
    );
    for line in &plan.design.lines {
        let axis = match line.axis {
            Axis::X => "X",
            Axis::Y => "Y",
        };
        let _ = writeln!(
            src,
            "\n  ; line {}: {} steps of {:.3} mm along {axis}{}",
            line.name,
            line.steps,
            line.step_mm,
            if line.yaw_swing_deg != 0.0 {
                format!(", frames yawed ±{:.3}°", line.yaw_swing_deg)
            } else {
                String::new()
            },
        );
        if line.height_swing_mm != 0.0 {
            let _ = writeln!(
                src,
                "  ; frames 2 and 3 of every four raised {:.3} mm",
                line.height_swing_mm
            );
        }
        let _ = writeln!(src, "  PTP {}", start_var(line));
        let _ = writeln!(src, "  SE_OPEN(\"{}_controller.csv\")", line.name);
        for k in 0..=line.steps {
            if k > 0 {
                let ([dx, dy, dz], turn) = step_move(line, k);
                let _ = writeln!(
                    src,
                    "  LIN_REL {{X {},Y {},Z {},A {},B 0.0,C 0.0}} #BASE",
                    num(dx, 4),
                    num(dy, 4),
                    num(dz, 4),
                    num(turn, 4)
                );
            }
            let _ = writeln!(
                src,
                "  PULSE($OUT[SE_TRIGGER],TRUE,0.1)\n  WAIT FOR $IN[SE_FRAME_DONE]\n  SE_LOG({k})"
            );
        }
        let _ = writeln!(src, "  SE_CLOSE( )");
    }
    let _ = writeln!(src, "END");
    src.push_str(LOG_ROUTINES);

    let mut dat = String::new();
    let _ = writeln!(dat, "&ACCESS RVP\n&REL 1\nDEFDAT {name}");
    let _ = writeln!(
        dat,
        "  ; The camera point as the TCP (mm, flange frame), the plan's base, the camera's I/O."
    );
    let camera = Frame::translation(nalgebra::Vector3::from(plan.head.camera_point_mm) * 1e-3);
    let _ = writeln!(dat, "  DECL FRAME SE_TOOL={}", frame_krl(&camera));
    let _ = writeln!(
        dat,
        "  DECL FRAME SE_BASE={}",
        frame_krl(&plan.robot.base.frame().inverse())
    );
    let _ = writeln!(
        dat,
        "  DECL INT SE_TRIGGER=1\n  DECL INT SE_FRAME_DONE=1\n  DECL INT SE_HANDLE=0\n  DECL STATE_T SE_STAT\n  DECL MODUS_T SE_MODE=#SYNC"
    );
    for (line, q) in plan.design.lines.iter().zip(starts) {
        let axes: Vec<String> = q
            .iter()
            .enumerate()
            .map(|(i, v)| format!("A{} {}", i + 1, num(v.to_degrees(), 6)))
            .collect();
        let _ = writeln!(
            dat,
            "  DECL E6AXIS {}={{{},E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0}}",
            start_var(line),
            axes.join(",")
        );
    }
    let _ = writeln!(dat, "ENDDAT");
    (src, dat)
}

/// The log's open, row and close, with KUKA.CWRITE.
const LOG_ROUTINES: &str = r#"
DEF SE_OPEN(FILE[]:IN)
  DECL CHAR FILE[]
  CWRITE($FCT_CALL,SE_STAT,SE_MODE,"krl_fopen",FILE[],"w",SE_HANDLE)
  CWRITE($FCT_CALL,SE_STAT,SE_MODE,"krl_fwriteln",SE_HANDLE,"frame,A1,A2,A3,A4,A5,A6,X,Y,Z,A,B,C")
END

DEF SE_LOG(K:IN)
  DECL INT K
  DECL E6AXIS AX
  DECL E6POS P
  AX = $AXIS_ACT
  P = $POS_ACT
  CWRITE($FCT_CALL,SE_STAT,SE_MODE,"krl_fwriteln",SE_HANDLE,"frame_%04d.png,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f",K,AX.A1,AX.A2,AX.A3,AX.A4,AX.A5,AX.A6,P.X,P.Y,P.Z,P.A,P.B,P.C)
END

DEF SE_CLOSE( )
  CWRITE($FCT_CALL,SE_STAT,SE_MODE,"krl_fclose",SE_HANDLE)
END
"#;
