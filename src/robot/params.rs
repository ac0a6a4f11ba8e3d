//! Named kinematic parameters and the selections of them that are identified.
//!
//! Every parameter has a name used in every report: `phi3`, `alpha5`, `a2`,
//! `d6`, `beta2`, `k4` (joint gain), `lambda4` (joint offset), `tool_x`,
//! `base_rz`, …. Values are SI: angles in rad, lengths in m, gains unitless.

use std::fmt;

use super::RobotError;
use super::model::Robot;

/// What a parameter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ParamKind {
    /// Joint-angle error φᵢ (rad), added to the joint angle.
    Phi,
    /// x-twist αᵢ (rad).
    Alpha,
    /// Link length aᵢ (m).
    A,
    /// Link offset dᵢ (m); DH and GDH joints only.
    D,
    /// y-twist βᵢ (rad); NPA-DH and GDH joints only.
    Beta,
    /// Tool (EE reference) point x in the last frame (m).
    ToolX,
    /// Tool point y in the last frame (m).
    ToolY,
    /// Tool point z in the last frame (m).
    ToolZ,
    /// Joint gain kᵢ of `φ = k·ψ + λ` (Eq 68), unitless.
    Gain,
    /// Joint offset λᵢ of Eq 68 (rad). Acts exactly like φᵢ: select one of them.
    Offset,
    /// Base origin x in the world (m).
    BaseX,
    /// Base origin y (m).
    BaseY,
    /// Base origin z (m).
    BaseZ,
    /// Base ZYX Euler angle about z (rad).
    BaseRz,
    /// Base ZYX Euler angle about y (rad).
    BaseRy,
    /// Base ZYX Euler angle about x (rad).
    BaseRx,
}

impl ParamKind {
    /// The tool-point offsets, x, y, z.
    pub const TOOL: [ParamKind; 3] = [ParamKind::ToolX, ParamKind::ToolY, ParamKind::ToolZ];

    /// The base pose's errors, x, y, z, then rz, ry, rx.
    pub const BASE: [ParamKind; 6] = [
        ParamKind::BaseX,
        ParamKind::BaseY,
        ParamKind::BaseZ,
        ParamKind::BaseRz,
        ParamKind::BaseRy,
        ParamKind::BaseRx,
    ];

    /// Whether the kind belongs to a joint (named with the joint number).
    pub fn is_joint(self) -> bool {
        matches!(
            self,
            ParamKind::Phi
                | ParamKind::Alpha
                | ParamKind::A
                | ParamKind::D
                | ParamKind::Beta
                | ParamKind::Gain
                | ParamKind::Offset
        )
    }

    /// Whether the parameter is a length (m) rather than an angle or a gain.
    pub fn is_length(self) -> bool {
        matches!(
            self,
            ParamKind::A
                | ParamKind::D
                | ParamKind::ToolX
                | ParamKind::ToolY
                | ParamKind::ToolZ
                | ParamKind::BaseX
                | ParamKind::BaseY
                | ParamKind::BaseZ
        )
    }

    /// The SI unit of the parameter's value.
    pub fn unit(self) -> &'static str {
        if self.is_length() {
            "m"
        } else if self == ParamKind::Gain {
            "1"
        } else {
            "rad"
        }
    }

    fn prefix(self) -> &'static str {
        match self {
            ParamKind::Phi => "phi",
            ParamKind::Alpha => "alpha",
            ParamKind::A => "a",
            ParamKind::D => "d",
            ParamKind::Beta => "beta",
            ParamKind::Gain => "k",
            ParamKind::Offset => "lambda",
            ParamKind::ToolX => "tool_x",
            ParamKind::ToolY => "tool_y",
            ParamKind::ToolZ => "tool_z",
            ParamKind::BaseX => "base_x",
            ParamKind::BaseY => "base_y",
            ParamKind::BaseZ => "base_z",
            ParamKind::BaseRz => "base_rz",
            ParamKind::BaseRy => "base_ry",
            ParamKind::BaseRx => "base_rx",
        }
    }
}

/// One parameter: its kind and, for joint parameters, the joint (1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId {
    /// What it is.
    pub kind: ParamKind,
    /// Joint number 1..=n for joint kinds, 0 otherwise.
    pub joint: usize,
}

impl ParamId {
    /// A joint parameter (joint 1-based).
    pub fn joint(kind: ParamKind, joint: usize) -> Self {
        ParamId { kind, joint }
    }

    /// A tool or base parameter.
    pub fn global(kind: ParamKind) -> Self {
        ParamId { kind, joint: 0 }
    }

    /// Parses a name such as `phi3`, `d6`, `lambda2`, `tool_z`, `base_rx`.
    pub fn parse(name: &str) -> Result<Self, RobotError> {
        let unknown = || RobotError::UnknownParameter(name.to_string());
        for kind in ParamKind::TOOL.into_iter().chain(ParamKind::BASE) {
            if name == kind.prefix() {
                return Ok(ParamId::global(kind));
            }
        }
        let split = name
            .find(|c: char| c.is_ascii_digit())
            .ok_or_else(unknown)?;
        let (prefix, digits) = name.split_at(split);
        let joint: usize = digits.parse().map_err(|_| unknown())?;
        if joint == 0 {
            return Err(unknown());
        }
        let kind = match prefix {
            "phi" => ParamKind::Phi,
            "alpha" => ParamKind::Alpha,
            "a" => ParamKind::A,
            "d" => ParamKind::D,
            "beta" => ParamKind::Beta,
            "k" => ParamKind::Gain,
            "lambda" => ParamKind::Offset,
            _ => return Err(unknown()),
        };
        Ok(ParamId::joint(kind, joint))
    }
}

impl fmt::Display for ParamId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.kind.is_joint() {
            write!(f, "{}{}", self.kind.prefix(), self.joint)
        } else {
            f.write_str(self.kind.prefix())
        }
    }
}

/// An ordered selection of parameters: the columns of an identification
/// Jacobian.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamSet {
    ids: Vec<ParamId>,
}

/// The groups a selection string may name besides single parameters.
pub const GROUPS: &[&str] = &["geometric", "dh", "beta", "tool", "gain", "offset", "base"];

impl ParamSet {
    /// A selection from explicit ids, checked against the robot: every id
    /// exists for its joint's link form and none repeats.
    pub fn new(robot: &Robot, ids: Vec<ParamId>) -> Result<Self, RobotError> {
        for (i, id) in ids.iter().enumerate() {
            robot.check_param(*id)?;
            if ids[..i].contains(id) {
                return Err(RobotError::DuplicateParameter(id.to_string()));
            }
        }
        Ok(ParamSet { ids })
    }

    /// No parameter: the robot held at its model while other unknowns (the
    /// head's) are identified.
    pub fn none() -> Self {
        ParamSet { ids: Vec::new() }
    }

    /// [`ParamSet::geometric`], or [`ParamSet::none`] with the robot held.
    pub fn geometric_unless_held(robot: &Robot, held: bool) -> Self {
        if held {
            ParamSet::none()
        } else {
            ParamSet::geometric(robot)
        }
    }

    /// The geometric parameters in the paper's order: φ₁…φₙ, α₁…αₙ, a₁…aₙ,
    /// then d for the joints that have it, then β for the joints that have
    /// it. For an all-DH six-axis robot these are the paper's 24.
    pub fn geometric(robot: &Robot) -> Self {
        let n = robot.joints.len();
        let mut ids = Vec::new();
        for kind in [ParamKind::Phi, ParamKind::Alpha, ParamKind::A] {
            ids.extend((1..=n).map(|j| ParamId::joint(kind, j)));
        }
        ids.extend(
            (1..=n)
                .filter(|&j| robot.joints[j - 1].form.has_d())
                .map(|j| ParamId::joint(ParamKind::D, j)),
        );
        ids.extend(
            (1..=n)
                .filter(|&j| robot.joints[j - 1].form.has_beta())
                .map(|j| ParamId::joint(ParamKind::Beta, j)),
        );
        ParamSet { ids }
    }

    /// Parses a comma-separated list of names and groups (`geometric`, `dh`
    /// (same), `beta`, `tool`, `gain`, `offset`, `base`).
    pub fn parse(robot: &Robot, spec: &str) -> Result<Self, RobotError> {
        let n = robot.joints.len();
        let mut ids: Vec<ParamId> = Vec::new();
        let push = |id: ParamId, ids: &mut Vec<ParamId>| {
            if !ids.contains(&id) {
                ids.push(id);
            }
        };
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match item {
                "geometric" | "dh" => {
                    for id in ParamSet::geometric(robot).ids {
                        push(id, &mut ids);
                    }
                }
                "beta" => {
                    for j in (1..=n).filter(|&j| robot.joints[j - 1].form.has_beta()) {
                        push(ParamId::joint(ParamKind::Beta, j), &mut ids);
                    }
                }
                "tool" => {
                    for k in ParamKind::TOOL {
                        push(ParamId::global(k), &mut ids);
                    }
                }
                "gain" => (1..=n).for_each(|j| push(ParamId::joint(ParamKind::Gain, j), &mut ids)),
                "offset" => {
                    (1..=n).for_each(|j| push(ParamId::joint(ParamKind::Offset, j), &mut ids))
                }
                "base" => {
                    for k in ParamKind::BASE {
                        push(ParamId::global(k), &mut ids);
                    }
                }
                name => {
                    let id = ParamId::parse(name)?;
                    robot.check_param(id)?;
                    push(id, &mut ids);
                }
            }
        }
        ParamSet::new(robot, ids)
    }

    /// The parameters, in column order.
    pub fn ids(&self) -> &[ParamId] {
        &self.ids
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the selection is empty.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The names, in column order.
    pub fn names(&self) -> Vec<String> {
        self.ids.iter().map(ToString::to_string).collect()
    }

    /// Position of a parameter in the selection.
    pub fn index_of(&self, id: ParamId) -> Option<usize> {
        self.ids.iter().position(|x| *x == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for name in [
            "phi3", "alpha5", "a2", "d6", "beta2", "k4", "lambda4", "tool_z", "base_rx",
        ] {
            assert_eq!(ParamId::parse(name).unwrap().to_string(), name);
        }
        assert!(ParamId::parse("gamma2").is_err());
        assert!(ParamId::parse("phi0").is_err());
        assert!(ParamId::parse("phi").is_err());
    }
}
