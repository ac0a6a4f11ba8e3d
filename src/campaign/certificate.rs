//! A rule's calibration certificate: per graduation its correction and
//! the correction's uncertainty.
//!
//! CSV `mark,correction_um,sigma_um`, one row per graduation: `mark` the
//! graduation's number on the rule (an integer), `correction_um` its
//! actual position minus `mark × pitch` along growing numbers (µm, what is
//! added to the nominal position), `sigma_um` the correction's 1σ (µm,
//! positive). Every problem is reported with the file, line and column.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::campaign::table::{self, CsvError, Problem};

/// One certified graduation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CertifiedMark {
    /// Actual position minus nominal along growing numbers (µm).
    pub correction_um: f64,
    /// 1σ of the correction (µm).
    pub sigma_um: f64,
}

/// A rule's certificate: the certified graduations by number.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// The file it was read from.
    pub path: PathBuf,
    /// Per graduation number its correction.
    pub marks: BTreeMap<i64, CertifiedMark>,
}

impl Certificate {
    /// Mark `i`'s correction, if certified.
    pub fn mark(&self, i: i64) -> Option<CertifiedMark> {
        self.marks.get(&i).copied()
    }
}

const COLUMNS: [&str; 2] = ["correction_um", "sigma_um"];

/// Reads a certificate (see the module's documentation). A mark listed
/// twice, a number that is not an integer, or a σ that is not positive is
/// an error naming the line.
pub fn read_certificate(path: &Path) -> Result<Certificate, CsvError> {
    let unknown = |c: &str| {
        Some(format!(
            "unexpected column `{c}` (expected mark, correction_um, sigma_um)"
        ))
    };
    let t = table::read_labelled(path, "mark", &COLUMNS, &unknown)?;
    let bad = |line: usize, problem: String| CsvError {
        path: path.to_path_buf(),
        problem: Problem::Malformed { line, problem },
    };
    let mut marks = BTreeMap::new();
    for r in t.rows {
        let mark: i64 = r
            .frame
            .parse()
            .map_err(|_| bad(r.line, format!("mark `{}` is not a whole number", r.frame)))?;
        let (correction_um, sigma_um) = (r.values[0], r.values[1]);
        if sigma_um <= 0.0 {
            return Err(bad(r.line, format!("sigma_um {sigma_um} must be positive")));
        }
        if marks
            .insert(
                mark,
                CertifiedMark {
                    correction_um,
                    sigma_um,
                },
            )
            .is_some()
        {
            return Err(bad(r.line, format!("mark {mark} is listed twice")));
        }
    }
    Ok(Certificate {
        path: path.to_path_buf(),
        marks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Certificate, CsvError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cert.csv");
        std::fs::write(&p, text).unwrap();
        read_certificate(&p)
    }

    #[test]
    fn a_certificate_is_read_by_mark() {
        let c = read("mark,correction_um,sigma_um\n0,1.5,0.3\n10,-2.25,0.3\n").unwrap();
        assert_eq!(c.marks.len(), 2);
        let m = c.mark(10).unwrap();
        approx::assert_abs_diff_eq!(m.correction_um, -2.25, epsilon = 1e-12);
        assert!(c.mark(5).is_none());
    }

    #[test]
    fn bad_rows_are_named_by_line() {
        let e = read("mark,correction_um,sigma_um\n0,1.5,0.3\n0,1,0.3\n").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("twice"),
            "{e}"
        );
        let e = read("mark,correction_um,sigma_um\n1.5,1,0.3\n").unwrap_err();
        assert!(e.to_string().contains("not a whole number"), "{e}");
        let e = read("mark,correction_um,sigma_um\n1,1,0\n").unwrap_err();
        assert!(e.to_string().contains("must be positive"), "{e}");
        let e = read("mark,correction\n1,1\n").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }
}
