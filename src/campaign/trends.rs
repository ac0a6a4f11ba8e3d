//! Which lines' ruler yaw and flat slope are free: every line's (the
//! default), or only those named (`--free y1.yaw,x2.slope`, `--free yaw`
//! for every line's yaw alone).

use serde::{Deserialize, Serialize};

/// A line's drift that can be free.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Trend {
    /// The ruler's yaw on its plate (a turn of the camera's readings).
    Yaw,
    /// The flat's slope along the line (a straight line in z).
    Slope,
}

impl Trend {
    fn name(self) -> &'static str {
        match self {
            Trend::Yaw => "yaw",
            Trend::Slope => "slope",
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Trend::Yaw => "ruler yaw",
            Trend::Slope => "flat slope",
        }
    }
}

/// One named drift: a line's (`y1.yaw`) or, without a line, every line's
/// (`yaw`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrendName {
    /// The line; `None`: every line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<String>,
    /// Which drift.
    pub trend: Trend,
}

impl TrendName {
    /// `yaw`, `slope`, `LINE.yaw` or `LINE.slope`; `None` for anything
    /// else.
    pub fn parse(item: &str) -> Option<TrendName> {
        let trend = |t: &str| match t {
            "yaw" => Some(Trend::Yaw),
            "slope" => Some(Trend::Slope),
            _ => None,
        };
        match item.rsplit_once('.') {
            Some((line, t)) if !line.is_empty() => Some(TrendName {
                line: Some(line.to_string()),
                trend: trend(t)?,
            }),
            Some(_) => None,
            None => Some(TrendName {
                line: None,
                trend: trend(item)?,
            }),
        }
    }

    /// For files and people: `y1.yaw`, `slope`.
    pub fn text(&self) -> String {
        match &self.line {
            Some(l) => format!("{l}.{}", self.trend.name()),
            None => self.trend.name().to_string(),
        }
    }
}

/// Which drifts are free where trends are free at all: empty `only`,
/// every line's yaw and slope; otherwise just the named.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrendSelection {
    /// The drifts named free; empty: all of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub only: Vec<TrendName>,
}

impl TrendSelection {
    /// Whether line `line`'s drift `trend` is free.
    pub fn frees(&self, line: &str, trend: Trend) -> bool {
        self.only.is_empty()
            || (self.only.iter())
                .any(|n| n.trend == trend && n.line.as_deref().is_none_or(|l| l == line))
    }

    /// Whether drift `trend` is free on some line (on every line where
    /// none is named).
    pub fn frees_any(&self, trend: Trend) -> bool {
        self.only.is_empty() || self.only.iter().any(|n| n.trend == trend)
    }

    /// Checks the named lines against a campaign's or a design's `lines`:
    /// the message names a line that is none of them.
    pub fn check(&self, lines: &[&str]) -> Result<(), String> {
        match (self.only.iter()).find(|n| n.line.as_deref().is_some_and(|l| !lines.contains(&l))) {
            Some(n) => Err(format!(
                "{}: no line {} (lines: {})",
                n.text(),
                n.line.as_deref().unwrap_or_default(),
                lines.join(", ")
            )),
            None => Ok(()),
        }
    }

    /// For people: which drifts are free where only some are (`None`
    /// where every line's are).
    pub fn text(&self) -> Option<String> {
        (!self.only.is_empty()).then(|| {
            (self.only.iter())
                .map(|n| match &n.line {
                    Some(l) => format!("{l} {}", n.trend.describe()),
                    None => format!("every line's {}", n.trend.describe()),
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_select_their_lines() {
        let sel = TrendSelection {
            only: ["y1.yaw", "slope", "x.2.slope"]
                .iter()
                .map(|s| TrendName::parse(s).unwrap())
                .collect(),
        };
        assert_eq!(sel.only[2].line.as_deref(), Some("x.2"));
        assert!(sel.frees("y1", Trend::Yaw) && !sel.frees("y2", Trend::Yaw));
        assert!(sel.frees("y2", Trend::Slope) && sel.frees("x.2", Trend::Slope));
        assert!(TrendSelection::default().frees("any", Trend::Yaw));
        for bad in ["tilt", "y1.tilt", ".yaw", "camera_x"] {
            assert_eq!(TrendName::parse(bad), None, "{bad}");
        }
        let e = sel.check(&["y1", "y2"]).unwrap_err();
        assert!(e.contains("x.2.slope") && e.contains("y1, y2"), "{e}");
        assert!(sel.check(&["y1", "x.2"]).is_ok());
        assert_eq!(
            sel.text().unwrap(),
            "y1 ruler yaw, every line's flat slope, x.2 flat slope"
        );
        assert_eq!(TrendSelection::default().text(), None);
    }
}
