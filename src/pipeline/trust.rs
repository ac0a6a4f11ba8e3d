//! Which identified values to trust: the parameters determined alone (with
//! value and σ), the combinations determined only together (with value and
//! σ), and what is not determined, with why in words.

use serde::{Deserialize, Serialize};

use super::identification::Identification;
use crate::identify::head::{HeadParam, HeadUnit, TYPICAL_MAGNIFICATION};
use crate::identify::relative::{TYPICAL_ANGLE_RAD, TYPICAL_LENGTH_M, typical_errors_text};
use crate::identify::{Combination, DETERMINED_ALONE};
use crate::robot::{ParamKind, Robot};

/// A parameter determined alone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Determined {
    /// Parameter name (`a2`) or the combination in words.
    pub name: String,
    /// Identified error or the combination's value, in `unit`.
    pub value: f64,
    /// Its 1σ, in `unit`.
    pub sigma: f64,
    /// `mm`, `mrad`, `µm`, `µrad`, or `typical errors` for a combination
    /// of lengths and angles.
    pub unit: String,
}

/// A direction the campaign does not determine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Undetermined {
    /// The combination in words.
    pub combination: String,
    /// Why, in words.
    pub why: String,
}

/// What the identification determines, for people.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trust {
    /// Least identifiability to count as determined alone
    /// ([`DETERMINED_ALONE`]).
    pub threshold: f64,
    /// Parameters determined alone.
    pub alone: Vec<Determined>,
    /// Combinations of the others that are determined.
    pub combinations: Vec<Determined>,
    /// What is not determined.
    pub undetermined: Vec<Undetermined>,
    /// With robot and head both identified: of the determined directions,
    /// how many are the robot's alone, the head's alone, and the two
    /// together (each counted by its coefficients of 0.1 or more).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_head: Option<[usize; 3]>,
}

impl Trust {
    /// The determined values as lines for the calibrated robot's header.
    pub fn header_lines(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .alone
            .iter()
            .chain(&self.combinations)
            .map(|d| format!("{} = {:+.4} ± {:.4} {}", d.name, d.value, d.sigma, d.unit))
            .collect();
        v.push(format!(
            "Not determined ({}): {}",
            self.undetermined.len(),
            self.undetermined
                .iter()
                .map(|u| u.combination.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        ));
        v
    }
}

/// What an unknown of the identification is measured in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Unit {
    Length,
    Angle,
    Ratio,
}

impl Unit {
    fn typical(self) -> f64 {
        match self {
            Unit::Length => TYPICAL_LENGTH_M,
            Unit::Angle => TYPICAL_ANGLE_RAD,
            Unit::Ratio => TYPICAL_MAGNIFICATION,
        }
    }
}

/// The unit of every unknown: the robot's, then the head's.
fn units(id: &Identification) -> Vec<Unit> {
    let robot = id.set.ids().iter().map(|i| {
        if i.kind.is_length() {
            Unit::Length
        } else {
            Unit::Angle
        }
    });
    let head = id.head.iter().map(|p| match p.unit() {
        HeadUnit::Length => Unit::Length,
        HeadUnit::Angle => Unit::Angle,
        HeadUnit::Ratio => Unit::Ratio,
    });
    robot.chain(head).collect()
}

/// The value and σ of a combination given on the parameters in typical
/// errors, in µm, µrad, ppm or typical errors.
fn combination_value(c: &Combination, estimate: &[f64], units: &[Unit]) -> (f64, f64, String) {
    let value: f64 = c
        .coefficients
        .iter()
        .enumerate()
        .map(|(j, k)| k * estimate[j] / units[j].typical())
        .sum();
    let sigma = c.std.unwrap_or(f64::NAN);
    let used: Vec<Unit> = (0..c.coefficients.len())
        .filter(|&j| c.coefficients[j].abs() >= 0.005)
        .map(|j| units[j])
        .collect();
    let unit = used
        .first()
        .copied()
        .filter(|u| used.iter().all(|v| v == u));
    match unit {
        Some(u) => {
            let (per, name) = match u {
                Unit::Length => (1e6, "µm"),
                Unit::Angle => (1e6, "µrad"),
                Unit::Ratio => (1e6, "ppm"),
            };
            (
                value * u.typical() * per,
                sigma * u.typical() * per,
                name.into(),
            )
        }
        None => (
            value,
            sigma,
            format!("typical errors ({})", typical_errors_text()),
        ),
    }
}

/// Why a direction is not determined, from which parameters it holds and
/// the robot's geometry.
fn why_not(c: &Combination, id: &Identification, robot: &Robot) -> String {
    let ids = id.set.ids();
    let big: Vec<usize> = (0..c.coefficients.len())
        .filter(|&j| c.coefficients[j].abs() >= 0.1)
        .collect();
    let head: Vec<HeadParam> = big
        .iter()
        .filter_map(|&j| {
            j.checked_sub(ids.len())
                .and_then(|h| id.head.get(h))
                .copied()
        })
        .collect();
    if !head.is_empty() {
        return head_why(&head, big.len() - head.len());
    }
    let joints: Vec<usize> = big.iter().map(|&j| ids[j].joint).collect();
    let kinds: Vec<ParamKind> = big.iter().map(|&j| ids[j].kind).collect();
    let n = robot.dof();
    let parallel =
        |i: usize| (1..n).contains(&i) && robot.joints[i - 1].alpha_rad.sin().abs() < 0.01;
    if kinds.iter().all(|k| *k == ParamKind::D)
        && joints.len() == 2
        && joints[1] == joints[0] + 1
        && parallel(joints[0])
    {
        return format!(
            "parallel axes: axes {} and {} are parallel, so offsets along them are seen only as their sum",
            joints[0], joints[1]
        );
    }
    if joints.iter().all(|&j| j == n) {
        return "head geometry: along one edge every pose has the same tool axis, and this moves or turns the head along it by the same amount in every pose (docs/CAMPAIGN.md)".into();
    }
    if joints.iter().all(|&j| j == 1) && kinds.iter().all(|k| *k == ParamKind::D) {
        return "constant height: it shifts every pose along axis 1 by the same amount, which no relative move sees".into();
    }
    if joints.iter().all(|&j| j == 1) && kinds.contains(&ParamKind::Phi) {
        return "a turn about axis 1: it turns every move like a ruler yawed on the plate, which each line's free ruler yaw takes up".into();
    }
    NOT_EXCITED.into()
}

const NOT_EXCITED: &str = "the campaign's moves do not excite it: other lines, heights, yaws or the other wrist may (see `observe`)";

/// Why a direction holding head unknowns (and `robot` of the robot's) is
/// not determined.
fn head_why(head: &[HeadParam], robot: usize) -> String {
    if let [p] = head
        && robot == 0
        && let Some(why) = p.never_seen()
    {
        return format!("head: {why}");
    }
    let names = head.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ");
    if robot > 0 {
        return format!(
            "head and robot confounded: {names} and the robot's parameters move the measured points alike in these poses; the head procedure's moves (turns about A6, two heights) separate them"
        );
    }
    if head
        .iter()
        .all(|p| matches!(p, HeadParam::LaserX(_) | HeadParam::LaserY(_)))
    {
        return "head: the beams are square to the flat in every view, so the lasers' spots along it change no height".into();
    }
    if head.iter().all(|p| {
        matches!(
            p,
            HeadParam::CameraX | HeadParam::CameraY | HeadParam::CameraZ
        )
    }) {
        return "head: the head keeps its orientation along each line, so a shifted camera point moves every frame of a line alike, which the line's offset takes; turns about A6 or yaw swings within a line show it".into();
    }
    if head == [HeadParam::Magnification] {
        return "head: the mark and the edge sit at nearly the same place in every image, so a scale error reads nearly alike in every frame; frames with the mark far from the image centre show it".into();
    }
    if head
        .iter()
        .all(|p| matches!(p, HeadParam::AxisX | HeadParam::AxisY))
    {
        return "head: the camera point stays at one height over the ruler, so a tilted optical axis moves every frame's point alike; frames at two heights show it".into();
    }
    format!("head: {names} — {NOT_EXCITED}")
}

/// What the identification determines.
pub(super) fn trust(id: &Identification, robot: &Robot) -> Trust {
    let ident = &id.identified.identifiability;
    let units = units(id);
    let estimate = &id.identified.iteration.estimate;
    let alone = id
        .identified
        .parameters
        .iter()
        .zip(&units)
        .filter(|(p, _)| p.identifiable)
        .map(|(p, unit)| {
            let (per, unit) = match unit {
                Unit::Length => (1e3, "mm"),
                Unit::Angle => (1e3, "mrad"),
                Unit::Ratio => (1e6, "ppm"),
            };
            Determined {
                name: p.name.clone(),
                value: p.error * per,
                sigma: p.sigma * per,
                unit: unit.into(),
            }
        })
        .collect();
    let combinations = ident
        .determined_combinations
        .iter()
        .map(|c| {
            let (value, sigma, unit) = combination_value(c, estimate, &units);
            Determined {
                name: c.text.clone(),
                value,
                sigma,
                unit,
            }
        })
        .collect();
    let undetermined = ident
        .null_space
        .iter()
        .map(|c| Undetermined {
            combination: c.text.clone(),
            why: why_not(c, id, robot),
        })
        .collect();
    Trust {
        threshold: DETERMINED_ALONE,
        alone,
        combinations,
        undetermined,
        robot_head: robot_head_split(id),
    }
}

/// Of the determined directions, how many are the robot's alone, the
/// head's alone and the two together; `None` unless both were identified.
fn robot_head_split(id: &Identification) -> Option<[usize; 3]> {
    let n = id.set.len();
    if n == 0 || id.head.is_empty() {
        return None;
    }
    let params = &id.identified.parameters;
    let mut split = [0usize; 3];
    for (j, _) in params.iter().enumerate().filter(|(_, p)| p.identifiable) {
        split[usize::from(j >= n)] += 1;
    }
    for c in &id.identified.identifiability.determined_combinations {
        let big = |range: std::ops::Range<usize>| {
            (c.coefficients.get(range).unwrap_or(&[]).iter()).any(|k| k.abs() >= 0.1)
        };
        match (big(0..n), big(n..c.coefficients.len())) {
            (true, true) => split[2] += 1,
            (false, true) => split[1] += 1,
            _ => split[0] += 1,
        }
    }
    Some(split)
}

/// The trust list as text for people.
pub fn trust_text(t: &Trust) -> String {
    let mut s = format!(
        "determined alone ({}; identifiability ≥ {}):\n",
        t.alone.len(),
        t.threshold
    );
    for d in &t.alone {
        s.push_str(&format!(
            "  {} {:+.5} ± {:.5} {}\n",
            d.name, d.value, d.sigma, d.unit
        ));
    }
    s.push_str(&format!(
        "determined only in combination ({}):\n",
        t.combinations.len()
    ));
    for d in &t.combinations {
        s.push_str(&format!(
            "  {} = {:+.4} ± {:.4} {}\n",
            d.name, d.value, d.sigma, d.unit
        ));
    }
    if let Some([robot, head, both]) = t.robot_head {
        s.push_str(&format!(
            "robot and head: of the {} directions determined, {robot} are the robot's alone, {head} the head's alone and {both} the two together (no turn about A6 tells the last link from the camera point)\n",
            robot + head + both
        ));
    }
    s.push_str(&format!("not determined ({}):\n", t.undetermined.len()));
    for u in &t.undetermined {
        s.push_str(&format!("  {} — {}\n", u.combination, u.why));
    }
    s
}
