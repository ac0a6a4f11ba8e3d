//! The real executable, run in a temporary folder.

use std::process::Command;

fn straightedge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_straightedge"))
}

#[test]
fn simulate_paper_prints_the_table_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .current_dir(dir.path())
        .args(["simulate", "paper", "--json", "paper.json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("effective rank 21 of 24"), "{stdout}");
    assert!(stdout.contains("structural rank 20 of 24"));
    assert!(stdout.contains("0.71·d2 − 0.71·d3"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("paper.json")).unwrap())
            .unwrap();
    assert_eq!(json["paper_run"]["report"]["last"]["rank"], 21);
    assert_eq!(json["paper_run"]["report"]["termination"], "fit-tolerance");
    assert_eq!(json["names"][19], "d2");
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["paper.json".to_string()]);
}

#[test]
fn demo_runs_with_no_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = straightedge()
        .current_dir(dir.path())
        .arg("demo")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("Table 1"));
}

#[test]
fn usage_errors_exit_2_and_failures_exit_1() {
    let out = straightedge().arg("frobnicate").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = straightedge()
        .args(["simulate", "paper", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = straightedge().arg("--help").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("missing-folder").join("paper.json");
    let out = straightedge()
        .args(["simulate", "paper", "--json"])
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("paper.json"), "{stderr}");
}
