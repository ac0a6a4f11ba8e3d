//! The layout the code promises (issue: a layout that reads as the
//! pipeline), checked on the source itself: a stage imports only earlier
//! stages, the binary stays thin, long numeric code has seams.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every source file under `src/`, as (path relative to `src/`, text).
fn src() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let rel = p
                .strip_prefix(&root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (rel, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Functions (name, first line, lines) of a file: from `fn` to the closing
/// brace at the same indentation.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let indent = &l[..l.len() - t.len()];
        let t = t
            .strip_prefix("pub(crate) ")
            .or(t.strip_prefix("pub(super) "))
            .unwrap_or(t);
        let t = t.strip_prefix("pub ").unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        let Some(rest) = t.strip_prefix("fn ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let Some(open) = (i..lines.len()).find(|&j| {
            let s = lines[j].trim_end();
            s.ends_with('{') || s.ends_with(';')
        }) else {
            continue;
        };
        if lines[open].trim_end().ends_with(';') {
            continue;
        }
        let close = format!("{indent}}}");
        if let Some(end) = (open + 1..lines.len()).find(|&j| lines[j] == close) {
            out.push((name, i + 1, end - i + 1));
        }
    }
    out
}

#[test]
fn only_the_report_and_the_synthesis_itself_use_synth() {
    for (file, text) in src() {
        if file.starts_with("synth/") || file.starts_with("report/") || file == "main.rs" {
            continue;
        }
        for (n, l) in text.lines().enumerate() {
            // Doc examples may show synthetic data; code may not import it.
            if l.trim_start().starts_with("//") {
                continue;
            }
            assert!(!l.contains("crate::synth"), "src/{file}:{}: {l}", n + 1);
        }
    }
}

#[test]
fn the_report_formats_and_computes_no_kinematics() {
    for (file, text) in src() {
        if file.starts_with("report/") && file != "report/paper.rs" {
            assert!(
                !text.contains("crate::robot"),
                "src/{file} imports the robot"
            );
        }
    }
}

#[test]
fn the_binary_is_thin_and_no_function_needs_a_clippy_exemption() {
    let files = src();
    let main = &files.iter().find(|(f, _)| f == "main.rs").unwrap().1;
    assert!(
        main.lines().count() <= 300,
        "main.rs: {} lines",
        main.lines().count()
    );
    for (file, text) in &files {
        assert!(!text.contains("too_many_arguments"), "src/{file}");
    }
}

#[test]
fn long_numeric_code_has_seams() {
    for (file, text) in src() {
        for (name, line, n) in functions(&text) {
            // The renderer is the one exemption (exact area coverage in one pass).
            if file == "synth/ruler.rs" && name == "render" {
                continue;
            }
            assert!(n <= 150, "src/{file}:{line} fn {name}: {n} lines");
            if file.starts_with("pipeline/") {
                assert!(n <= 80, "stage src/{file}:{line} fn {name}: {n} lines");
            }
        }
    }
    // The counter itself, on a known shape.
    let f = functions(
        "fn a() {\n    x;\n}\n    pub fn b(\n        y: u8,\n    ) -> u8 {\n        y\n    }\n",
    );
    assert_eq!(f, [("a".to_string(), 1, 3), ("b".to_string(), 4, 5)]);
}
