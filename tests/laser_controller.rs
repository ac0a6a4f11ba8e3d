//! Laser and controller CSV files: round trips, the controller log checked
//! against nominal forward kinematics, and malformed files reported with the
//! file and the line.

use std::path::PathBuf;

use proptest::prelude::*;
use straightedge::campaign::controller::{
    ControllerRow, check_log, read_controller_csv, row_from_pose, write_controller_csv,
};
use straightedge::campaign::laser::{
    LaserModel, LaserSpec, heights, read_laser_csv, volts_for_height,
};
use straightedge::robot::{Robot, preset};

const HEADER: &str = "frame,A1,A2,A3,A4,A5,A6,X,Y,Z,A,B,C";

/// Writes `text` to a file named `name` in a fresh folder.
fn file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn joint_vectors() -> Vec<[f64; 6]> {
    vec![
        [0.0, -90.0, 90.0, 0.0, 45.0, 0.0],
        [10.0, -60.0, 100.0, 20.0, -30.0, 45.0],
        [-35.0, -110.0, 75.0, -120.0, 60.0, -170.0],
        [150.0, -20.0, 130.0, 200.0, -100.0, 300.0],
    ]
}

fn logged(robot: &Robot, axes_deg: &[[f64; 6]]) -> Vec<ControllerRow> {
    axes_deg
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let q: Vec<f64> = a.iter().map(|d| d.to_radians()).collect();
            row_from_pose(&format!("f{k:03}"), &q, &robot.tool_pose(&q).unwrap())
        })
        .collect()
}

fn same_rows(a: &[ControllerRow], b: &[ControllerRow]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.frame, y.frame);
        let xs = x.axes_deg.iter().chain(&x.xyz_mm).chain(&x.abc_deg);
        let ys = y.axes_deg.iter().chain(&y.xyz_mm).chain(&y.abc_deg);
        for (u, v) in xs.zip(ys) {
            assert!((u - v).abs() <= 1e-9, "{}: {u} vs {v}", x.frame);
        }
    }
}

/// Asserts that `msg` names the file and, when given, the line.
fn names(msg: &str, file_name: &str, line: Option<usize>) {
    assert!(msg.contains(file_name), "no file name in: {msg}");
    if let Some(n) = line {
        assert!(
            msg.contains(&format!("line {n}")),
            "no `line {n}` in: {msg}"
        );
    }
}

#[test]
fn controller_log_round_trips() {
    let rows = vec![
        ControllerRow {
            line: 0,
            frame: "f000".into(),
            axes_deg: [1.123456789, -90.5, 90.25, 0.0, -45.987654321, 359.0],
            xyz_mm: [1234.567890123, -0.000000001, 987.654321],
            abc_deg: [-179.999999999, 89.5, 0.123456789],
        },
        ControllerRow {
            line: 0,
            frame: "frame, with \"quotes\"".into(),
            axes_deg: [-1e-7, 2.0, 3.0, 4.0, 5.0, 6.0],
            xyz_mm: [0.0, 1e4, -2e3],
            abc_deg: [0.0, 0.0, 0.0],
        },
    ];
    let text = write_controller_csv(&rows);
    assert!(text.starts_with(HEADER));
    let (_dir, path) = file("log.csv", &text);
    let back = read_controller_csv(&path).unwrap();
    same_rows(&rows, &back);
    assert_eq!(back[0].line, 2);
    assert_eq!(back[1].line, 3);
}

#[test]
fn columns_are_found_by_name_in_any_order() {
    let text = "X, Y, Z, A, B, C, frame, A6, A5, A4, A3, A2, A1\n\
                1, 2, 3, 10, 20, 30, p1, 6, 5, 4, 3, 2, 1\n";
    let (_dir, path) = file("shuffled.csv", text);
    let rows = read_controller_csv(&path).unwrap();
    assert_eq!(rows[0].frame, "p1");
    assert_eq!(rows[0].axes_deg, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(rows[0].xyz_mm, [1.0, 2.0, 3.0]);
    assert_eq!(rows[0].abc_deg, [10.0, 20.0, 30.0]);
}

#[test]
fn log_from_nominal_kinematics_passes_the_check() {
    let robot = preset::kr15_2();
    let rows = logged(&robot, &joint_vectors());
    // Through the file as well: the written precision must not matter.
    let (_dir, path) = file("nominal.csv", &write_controller_csv(&rows));
    let back = read_controller_csv(&path).unwrap();
    for r in [&rows, &back] {
        let c = check_log(&robot, r, 1e-6, 1e-6).unwrap();
        assert!(c.consistent, "{}", c.message);
        assert_eq!(c.rows, 4);
        assert!(c.max_position_mm < 1e-6 && c.max_rotation_deg < 1e-6);
        assert!(c.message.contains("agrees"), "{}", c.message);
    }
}

#[test]
fn log_with_a2_shifted_by_one_degree_fails_the_check() {
    let robot = preset::kr15_2();
    let good = logged(&robot, &joint_vectors());
    let mut rows = good.clone();
    for r in &mut rows {
        r.axes_deg[1] += 1.0;
    }
    let (_dir, path) = file("shifted.csv", &write_controller_csv(&rows));
    let back = read_controller_csv(&path).unwrap();
    let c = check_log(&robot, &back, 0.01, 0.001).unwrap();
    assert!(!c.consistent);
    // A 1° error at the shoulder moves the TCP by centimetres.
    assert!(c.max_position_mm > 5.0, "{}", c.max_position_mm);
    assert!(
        (c.max_rotation_deg - 1.0).abs() < 1e-6,
        "{}",
        c.max_rotation_deg
    );
    let line = c.worst_line.unwrap();
    assert!((2..=5).contains(&line));
    assert!(c.message.contains("disagrees"), "{}", c.message);
    assert!(c.message.contains(&format!("line {line}")), "{}", c.message);
    // The same rows with only one shifted: that row's line is named.
    let mut one = good;
    one[2].axes_deg[1] += 1.0;
    one[2].line = 4;
    let c = check_log(&robot, &one, 0.01, 0.001).unwrap();
    assert_eq!(c.worst_line, Some(4));
    assert!(c.message.contains("line 4"), "{}", c.message);
}

#[test]
fn check_log_rejects_bad_tolerances_and_wrong_robots() {
    let robot = preset::kr15_2();
    let rows = logged(&robot, &joint_vectors());
    assert!(check_log(&robot, &rows, 0.0, 1.0).is_err());
    assert!(check_log(&robot, &rows, 1.0, f64::NAN).is_err());
    let mut five = robot.clone();
    five.joints.pop();
    let e = check_log(&five, &rows, 1.0, 1.0).unwrap_err();
    assert!(e.to_string().contains("joint values"), "{e}");
    let c = check_log(&robot, &[], 1.0, 1.0).unwrap();
    assert!(!c.consistent && c.worst_line.is_none());
}

#[test]
fn bad_controller_logs_name_file_and_line() {
    let row = "f1,1,2,3,4,5,6,100,200,300,10,20,30";
    let cases: Vec<(&str, String, usize, &str)> = vec![
        (
            "a7.csv",
            format!("{HEADER},A7\n{row},7\n"),
            1,
            "unknown axis column `A7`",
        ),
        (
            "missing.csv",
            "frame,A1,A2,A3,A4,A5,X,Y,Z,A,B,C\nf,1,2,3,4,5,1,2,3,4,5,6\n".to_string(),
            1,
            "missing column `A6`",
        ),
        (
            "twelve.csv",
            format!("{HEADER}\n{row}\nf2,1,2,3,4,5,6,100,200,300,10,20\n"),
            3,
            "12 fields",
        ),
        (
            "abc.csv",
            format!("{HEADER}\n{row}\n{row}\nf3,1,2,3,4,5,6,abc,200,300,10,20,30\n"),
            4,
            "column X: `abc` is not a number",
        ),
        (
            "nan.csv",
            format!("{HEADER}\nf1,1,2,NaN,4,5,6,100,200,300,10,20,30\n"),
            2,
            "column A3",
        ),
        ("empty.csv", String::new(), 1, "no data rows"),
        ("header_only.csv", format!("{HEADER}\n"), 2, "no data rows"),
    ];
    for (name, text, line, what) in cases {
        let (_dir, path) = file(name, &text);
        let e = read_controller_csv(&path).unwrap_err();
        let msg = e.to_string();
        names(&msg, name, Some(line));
        assert!(msg.contains(what), "{name}: {msg}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no_such_log.csv");
    let msg = read_controller_csv(&path).unwrap_err().to_string();
    names(&msg, "no_such_log.csv", None);
}

fn laser(name: &str, model: LaserModel, x_mm: f64) -> LaserSpec {
    LaserSpec {
        name: name.to_string(),
        model,
        mm_per_v: None,
        offset_mm: 1.0,
        range_mm: [0.0, 4.0],
        position_mm: [x_mm, 0.0, 50.0],
        noise_mm: None,
    }
}

#[test]
fn laser_file_reads_to_heights() {
    let text = "frame , v2 , v1\n\
                f1, 4.0, 3.0\n\
                \n\
                f2, -2.0, 10.0\n";
    let (_dir, path) = file("lasers.csv", text);
    let rows = read_laser_csv(&path, 2).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[0].line, rows[0].frame.as_str()), (2, "f1"));
    assert_eq!(rows[0].volts, [3.0, 4.0]);
    // The blank line still counts.
    assert_eq!(rows[1].line, 4);
    let specs = [
        laser("L1", LaserModel::M5L10, 0.0),
        laser("L2", LaserModel::M52L2, 40.0),
    ];
    // 1 + 0.2·3 = 1.6 mm and 1 + 0.5·4 = 3.0 mm.
    let h = heights(&specs, &rows[0].volts).unwrap();
    assert!((h.heights_mm[0].unwrap() - 1.6).abs() < 1e-12);
    assert!((h.heights_mm[1].unwrap() - 3.0).abs() < 1e-12);
    assert!((h.tilt_rad.unwrap() - (1.4_f64).atan2(40.0)).abs() < 1e-12);
    // 1 + 0.2·10 = 3 mm in range; 1 − 0.5·2 = 0 mm on the range's end.
    let h = heights(&specs, &rows[1].volts).unwrap();
    assert!(h.flags.is_empty(), "{:?}", h.flags);
    let h = heights(&specs, &[20.0, 0.0]).unwrap();
    assert_eq!(h.flags, ["laser L1: 5 mm outside its range 0–4 mm"]);
    assert!(h.mean_mm.is_none() && h.tilt_rad.is_none());
}

#[test]
fn windows_line_ends_and_spreadsheet_leftovers_keep_line_numbers() {
    let text = "\u{feff}frame,v1\r\nf1,1.5\r\n\r\n , \r\nf2,2.5\r\n,\r\nf3,x\r\n";
    let (_dir, path) = file("crlf.csv", text);
    let msg = read_laser_csv(&path, 1).unwrap_err().to_string();
    names(&msg, "crlf.csv", Some(7));
    let (_dir, path) = file("crlf_ok.csv", &text.replace("f3,x", "f3,3.5"));
    let rows = read_laser_csv(&path, 1).unwrap();
    let lines: Vec<usize> = rows.iter().map(|r| r.line).collect();
    assert_eq!(lines, [2, 5, 7]);
}

#[test]
fn bad_laser_files_name_file_and_line() {
    let cases: Vec<(&str, &str, usize, &str)> = vec![
        (
            "v3.csv",
            "frame,v1,v2,v3\nf,1,2,3\n",
            1,
            "unexpected column `v3`",
        ),
        ("nov2.csv", "frame,v1\nf,1\n", 1, "missing column `v2`"),
        ("noframe.csv", "v1,v2\n1,2\n", 1, "missing column `frame`"),
        ("twice.csv", "frame,v1,v1\nf,1,2\n", 1, "appears twice"),
        ("fields.csv", "frame,v1,v2\nf1,1,2\nf2,1\n", 3, "2 fields"),
        (
            "abc.csv",
            "frame,v1,v2\nf1,1,2\nf2,abc,2\n",
            3,
            "column v1: `abc` is not a number",
        ),
        ("inf.csv", "frame,v1,v2\nf1,1,inf\n", 2, "column v2"),
        ("nan.csv", "frame,v1,v2\nf1,NaN,1\n", 2, "column v1"),
        ("blank.csv", "frame,v1,v2\nf1,,1\n", 2, "column v1 is empty"),
        ("empty.csv", "", 1, "no data rows"),
        ("header_only.csv", "frame,v1,v2\n", 2, "no data rows"),
    ];
    for (name, text, line, what) in cases {
        let (_dir, path) = file(name, text);
        let msg = read_laser_csv(&path, 2).unwrap_err().to_string();
        names(&msg, name, Some(line));
        assert!(msg.contains(what), "{name}: {msg}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no_such_lasers.csv");
    let msg = read_laser_csv(&path, 2).unwrap_err().to_string();
    names(&msg, "no_such_lasers.csv", None);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn any_nominal_pose_survives_the_file_and_the_check(
        a in prop::array::uniform6(-170.0_f64..170.0),
    ) {
        let robot = preset::kr15_2();
        let rows = logged(&robot, &[a]);
        let (_dir, path) = file("p.csv", &write_controller_csv(&rows));
        let back = read_controller_csv(&path).unwrap();
        same_rows(&rows, &back);
        let c = check_log(&robot, &back, 1e-6, 1e-5).unwrap();
        prop_assert!(c.consistent, "{}", c.message);
    }

    #[test]
    fn heights_invert_to_volts(h in 0.0_f64..4.0, m52 in any::<bool>()) {
        let model = if m52 { LaserModel::M52L2 } else { LaserModel::M5L10 };
        let s = laser("L1", model, 0.0);
        let v = volts_for_height(&s, h);
        let got = heights(std::slice::from_ref(&s), &[v]).unwrap();
        prop_assert!((got.heights_mm[0].unwrap() - h).abs() < 1e-12);
    }
}
