//! CSV files of a `frame` label and named numeric columns, with every
//! problem located by line and column; shared with [`crate::campaign::controller`].

use crate::io::Lines;
use std::path::Path;

/// What is wrong with a CSV file, located by line and column.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// The file cannot be opened or read.
    #[error("{0}")]
    Io(std::io::Error),
    /// The header line lacks a column or has one that does not belong.
    #[error("line {line}: {problem}")]
    Header {
        /// 1-based line of the header.
        line: usize,
        /// Which column is missing, unknown or repeated.
        problem: String,
    },
    /// A row that cannot be read (wrong number of fields, empty field).
    #[error("line {line}: {problem}")]
    Malformed {
        /// 1-based line of the row.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// A field that is not a number.
    #[error("line {line}, column {column}: `{text}` is not a number")]
    NotANumber {
        /// 1-based line of the row.
        line: usize,
        /// Column name from the header.
        column: String,
        /// The offending text.
        text: String,
    },
    /// A value that is NaN or infinite.
    #[error("line {line}, column {column}: `{text}` is not a finite value")]
    NonFinite {
        /// 1-based line of the row.
        line: usize,
        /// Column name from the header.
        column: String,
        /// The offending text.
        text: String,
    },
    /// A file without data rows.
    #[error("line {line}: the file has no data rows")]
    Empty {
        /// 1-based line where the first row was expected.
        line: usize,
    },
}

/// A CSV file that cannot be used: the file and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}{}{problem}", path.display(), if matches!(problem, Problem::Io(_)) { ": " } else { ", " })]
pub struct CsvError {
    /// The file.
    pub path: std::path::PathBuf,
    /// What is wrong, where.
    pub problem: Problem,
}

/// One data row: its line, its frame label and the numeric columns in
/// the order asked for.
pub(crate) struct Row {
    pub line: usize,
    pub frame: String,
    pub values: Vec<f64>,
}

const FRAME: &str = "frame";

/// A table read: its rows and the header's columns that were ignored.
pub(crate) struct Table {
    pub rows: Vec<Row>,
    /// Columns `unknown` let pass (e.g. a timestamp), in header order.
    pub ignored: Vec<String>,
}

/// Reads `path`: a header naming `frame` and every one of `columns`
/// (any order, names matched without regard to case). A column that is
/// not expected is passed to `unknown`: `Some(problem)` makes it an error,
/// `None` ignores it (listed in [`Table::ignored`]). Errors name the file.
pub(crate) fn read(
    path: &Path,
    columns: &[&str],
    unknown: &dyn Fn(&str) -> Option<String>,
) -> Result<Table, CsvError> {
    read_labelled(path, FRAME, columns, unknown)
}

/// [`read`] with another label column than `frame` (its text in
/// [`Row::frame`]).
pub(crate) fn read_labelled(
    path: &Path,
    label: &str,
    columns: &[&str],
    unknown: &dyn Fn(&str) -> Option<String>,
) -> Result<Table, CsvError> {
    read_rows(path, label, columns, unknown).map_err(|problem| CsvError {
        path: path.to_path_buf(),
        problem,
    })
}

/// [`read`], the problem located by line and column only.
fn read_rows(
    path: &Path,
    label: &str,
    columns: &[&str],
    unknown: &dyn Fn(&str) -> Option<String>,
) -> Result<Table, Problem> {
    // Read whole (logs are small) to count lines ourselves: csv's
    // record positions point before any blank lines it skipped.
    let bytes = std::fs::read(path).map_err(Problem::Io)?;
    let lines = Lines::new(&bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        // Field counts are checked here, to say which line and how many.
        .flexible(true)
        .from_reader(bytes.as_slice());
    let header = rdr.headers().map_err(|e| csv_problem(e, &lines))?.clone();
    let header_line = lines.of(header.position());
    if header.iter().all(str::is_empty) {
        return Err(Problem::Empty { line: header_line });
    }
    let (index, ignored) = column_index(&header, header_line, label, columns, unknown)?;
    let width = header.len();
    let mut rows = Vec::new();
    for record in rdr.records() {
        let record = record.map_err(|e| csv_problem(e, &lines))?;
        // Lines of only spaces or commas, as spreadsheets leave at the end.
        if record.iter().all(str::is_empty) {
            continue;
        }
        let line = lines.of(record.position());
        if record.len() != width {
            return Err(Problem::Malformed {
                line,
                problem: format!("{} fields, the header has {width}", record.len()),
            });
        }
        let frame = record[index[0]].to_string();
        if frame.is_empty() {
            return Err(Problem::Malformed {
                line,
                problem: format!("column {label} is empty"),
            });
        }
        let mut values = Vec::with_capacity(columns.len());
        for (&name, &i) in columns.iter().zip(&index[1..]) {
            let text = &record[i];
            if text.is_empty() {
                return Err(Problem::Malformed {
                    line,
                    problem: format!("column {name} is empty"),
                });
            }
            let v: f64 = text.parse().map_err(|_| Problem::NotANumber {
                line,
                column: name.to_string(),
                text: text.to_string(),
            })?;
            if !v.is_finite() {
                return Err(Problem::NonFinite {
                    line,
                    column: name.to_string(),
                    text: text.to_string(),
                });
            }
            values.push(v);
        }
        rows.push(Row {
            line,
            frame,
            values,
        });
    }
    if rows.is_empty() {
        return Err(Problem::Empty {
            line: header_line + 1,
        });
    }
    Ok(Table { rows, ignored })
}

/// Header position of the label then of each of `columns`, and the names
/// of the columns ignored.
fn column_index(
    header: &csv::StringRecord,
    line: usize,
    label: &str,
    columns: &[&str],
    unknown: &dyn Fn(&str) -> Option<String>,
) -> Result<(Vec<usize>, Vec<String>), Problem> {
    let wanted: Vec<&str> = std::iter::once(label)
        .chain(columns.iter().copied())
        .collect();
    let mut index: Vec<Option<usize>> = vec![None; wanted.len()];
    let mut ignored = Vec::new();
    for (i, raw) in header.iter().enumerate() {
        // Spreadsheets on Windows start the file with a byte-order mark.
        let name = raw.trim_start_matches('\u{feff}').trim();
        let Some(k) = wanted.iter().position(|w| w.eq_ignore_ascii_case(name)) else {
            let problem = if name.is_empty() {
                format!("column {} of the header has no name", i + 1)
            } else {
                match unknown(name) {
                    Some(problem) => problem,
                    None => {
                        ignored.push(name.to_string());
                        continue;
                    }
                }
            };
            return Err(Problem::Header { line, problem });
        };
        if index[k].is_some() {
            return Err(Problem::Header {
                line,
                problem: format!("column `{}` appears twice", wanted[k]),
            });
        }
        index[k] = Some(i);
    }
    let index = index
        .iter()
        .zip(&wanted)
        .map(|(i, w)| {
            i.ok_or_else(|| Problem::Header {
                line,
                problem: format!("missing column `{w}`"),
            })
        })
        .collect::<Result<_, _>>()?;
    Ok((index, ignored))
}

fn csv_problem(e: csv::Error, lines: &Lines<'_>) -> Problem {
    let line = lines.of(e.position());
    match e.into_kind() {
        csv::ErrorKind::Io(io) => Problem::Io(io),
        csv::ErrorKind::Utf8 { .. } => Problem::Malformed {
            line,
            problem: "not valid UTF-8 text".to_string(),
        },
        other => Problem::Malformed {
            line,
            problem: format!("{other:?}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_skip_blank_lines_before_a_record() {
        let text = b"h\r\n\r\n  \nrow\n";
        let lines = Lines::new(text);
        let mut pos = csv::Position::new();
        assert_eq!(lines.of(Some(&pos)), 1);
        pos.set_byte(3);
        assert_eq!(lines.of(Some(&pos)), 4);
        pos.set_byte(text.len() as u64);
        assert_eq!(lines.of(Some(&pos)), 5);
        assert_eq!(lines.of(None), 1);
    }
}
