//! Laser displacement sensors (MEL M5L/10, M52L/2, or any sensor with a
//! linear output described by its sensitivity): voltages to heights.
//!
//! A sensor's height is `height_mm = offset_mm + mm_per_v · volts`: the
//! distance from the sensor to the flat surface below it, so it increases
//! when the measurement head moves up. A reading outside the sensor's
//! measuring range is flagged and never used.
//!
//! Laser readings come as a CSV file `frame,v1,…,vN` (V), one row per
//! camera frame; every problem is reported with the file, the 1-based line
//! and the column.

use std::path::Path;

use crate::campaign::table;

use serde::{Deserialize, Serialize};

/// Errors of laser files and readings.
#[derive(Debug, thiserror::Error)]
pub enum LaserError {
    /// The CSV file cannot be used (file, line, column and what).
    #[error(transparent)]
    Csv(#[from] crate::campaign::table::CsvError),
    /// Readings and sensor descriptions do not pair up.
    #[error("{got} laser readings for {expected} sensors")]
    SensorCount {
        /// Sensors described.
        expected: usize,
        /// Readings given.
        got: usize,
    },
}

/// The sensor types of the measurement head.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LaserModel {
    /// MEL M5L/10: 1 V per 0.2 mm.
    #[serde(rename = "M5L/10", alias = "M5L10")]
    M5L10,
    /// MEL M52L/2: 1 V per 0.5 mm.
    #[serde(rename = "M52L/2", alias = "M52L2")]
    M52L2,
    /// Any other sensor with a linear output: its sensitivity
    /// ([`LaserSpec::mm_per_v`]) and reading noise
    /// ([`LaserSpec::noise_mm`]) come from its description.
    #[serde(rename = "custom")]
    Custom,
}

impl LaserModel {
    /// Sensitivity (mm per V) of a preset; `None` for a custom sensor.
    pub fn mm_per_v(self) -> Option<f64> {
        match self {
            LaserModel::M5L10 => Some(0.2),
            LaserModel::M52L2 => Some(0.5),
            LaserModel::Custom => None,
        }
    }

    /// The maker's name, as written in files: `M5L/10`, `M52L/2`, `custom`.
    pub fn name(self) -> &'static str {
        match self {
            LaserModel::M5L10 => "M5L/10",
            LaserModel::M52L2 => "M52L/2",
            LaserModel::Custom => "custom",
        }
    }

    /// 1σ of one reading (mm) when the description gives none: 0.5 µm for
    /// the M5L/10, 1.0 µm for the M52L/2; `None` for a custom sensor.
    pub fn default_noise_mm(self) -> Option<f64> {
        match self {
            LaserModel::M5L10 => Some(0.0005),
            LaserModel::M52L2 => Some(0.001),
            LaserModel::Custom => None,
        }
    }
}

impl std::fmt::Display for LaserModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One laser of the measurement head (`[[head.lasers]]` in a campaign
/// manifest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaserSpec {
    /// Name used in messages, e.g. `L1`.
    pub name: String,
    /// Sensor type: a preset fixes the sensitivity; `custom` takes it from
    /// `mm_per_v`.
    pub model: LaserModel,
    /// Sensitivity (mm per V) of a `custom` sensor; not given for a preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mm_per_v: Option<f64>,
    /// Height at 0 V (mm).
    pub offset_mm: f64,
    /// Valid measuring range `[lo, hi]` of the height (mm); readings outside
    /// are out of range.
    #[serde(deserialize_with = "crate::io::exact")]
    pub range_mm: [f64; 2],
    /// The point on the head, in the robot's flange frame (mm), that the
    /// laser's spot belongs to.
    #[serde(deserialize_with = "crate::io::exact")]
    pub position_mm: [f64; 3],
    /// 1σ of one reading (mm); the model's default when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_mm: Option<f64>,
}

impl LaserSpec {
    /// Checks the description; the message names the laser and the field.
    pub fn check(&self) -> Result<(), String> {
        let name = &self.name;
        if name.trim().is_empty() {
            return Err("laser name is empty".to_string());
        }
        if !self.offset_mm.is_finite() {
            return Err(format!(
                "laser {name}: offset_mm {} is not finite",
                self.offset_mm
            ));
        }
        let [lo, hi] = self.range_mm;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "laser {name}: range_mm [{lo}, {hi}] must be finite with lo < hi"
            ));
        }
        if self.position_mm.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "laser {name}: position_mm {:?} is not finite",
                self.position_mm
            ));
        }
        if let Some(s) = self.noise_mm
            && !(s.is_finite() && s > 0.0)
        {
            return Err(format!("laser {name}: noise_mm {s} must be positive"));
        }
        // Physically sensible sizes: a triangulation laser on a robot's
        // head reads within a metre, sits within 2 m of the flange, and is
        // noisier than 10 mm only when it is broken.
        let big = |field: &str, values: &[f64], max: f64| -> Result<(), String> {
            match values.iter().find(|v| v.abs() > max) {
                Some(v) => Err(format!("laser {name}: {field} {v} must be within ±{max}")),
                None => Ok(()),
            }
        };
        big("offset_mm", &[self.offset_mm], 1000.0)?;
        big("range_mm", &self.range_mm, 1000.0)?;
        big("position_mm", &self.position_mm, 2000.0)?;
        big(
            "noise_mm",
            &self.noise_mm.into_iter().collect::<Vec<_>>(),
            10.0,
        )?;
        if let Some(k) = self.mm_per_v
            && k.is_finite()
            && !(1e-4..=1000.0).contains(&k.abs())
        {
            return Err(format!(
                "laser {name}: mm_per_v {k} must be within 0.0001–1000 in size"
            ));
        }
        match (self.model, self.mm_per_v) {
            (LaserModel::Custom, None) => Err(format!(
                "laser {name}: a custom sensor needs mm_per_v (its sensitivity)"
            )),
            (LaserModel::Custom, Some(k)) if !(k.is_finite() && k != 0.0) => Err(format!(
                "laser {name}: mm_per_v {k} must be a non-zero number"
            )),
            (LaserModel::Custom, Some(_)) if self.noise_mm.is_none() => Err(format!(
                "laser {name}: a custom sensor needs noise_mm (1σ of one reading)"
            )),
            (LaserModel::Custom, Some(_)) => Ok(()),
            (model, Some(k)) => Err(format!(
                "laser {name}: mm_per_v {k} given for the {model}, whose sensitivity is fixed \
                 ({} mm/V); use model = \"custom\" for another sensor",
                model.mm_per_v().unwrap_or(f64::NAN)
            )),
            (_, None) => Ok(()),
        }
    }

    /// Sensitivity (mm per V): the preset's, or `mm_per_v` of a custom
    /// sensor (NaN for an unchecked description that lacks it, so that no
    /// reading of it is ever in range).
    pub fn sensitivity_mm_per_v(&self) -> f64 {
        self.model.mm_per_v().or(self.mm_per_v).unwrap_or(f64::NAN)
    }

    /// Height (mm) for a reading of `volts` (V), in range or not.
    pub fn height_mm(&self, volts: f64) -> f64 {
        self.offset_mm + self.sensitivity_mm_per_v() * volts
    }

    /// Whether a height (mm) lies in the measuring range (ends included).
    pub fn in_range(&self, height_mm: f64) -> bool {
        let [lo, hi] = self.range_mm;
        height_mm >= lo && height_mm <= hi
    }

    /// 1σ of one reading (mm): `noise_mm`, else the model's default (NaN
    /// for an unchecked custom description without one).
    pub fn sigma_mm(&self) -> f64 {
        self.noise_mm
            .or(self.model.default_noise_mm())
            .unwrap_or(f64::NAN)
    }

    /// The spot's point on the head in the flange frame (m), for use as a
    /// tool point.
    pub fn position_m(&self) -> [f64; 3] {
        self.position_mm.map(|v| v * 1e-3)
    }

    /// The middle of the measuring range (mm): the height the readings are
    /// taken from.
    pub fn mid_mm(&self) -> f64 {
        0.5 * (self.range_mm[0] + self.range_mm[1])
    }
}

/// The voltage (V) at which `spec` reads `height_mm` (mm); the inverse of
/// [`LaserSpec::height_mm`], for simulators.
pub fn volts_for_height(spec: &LaserSpec, height_mm: f64) -> f64 {
    (height_mm - spec.offset_mm) / spec.sensitivity_mm_per_v()
}

/// One row of a laser CSV file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LaserRow {
    /// 1-based line in the CSV file.
    pub line: usize,
    /// Frame label, matching the camera frame.
    pub frame: String,
    /// Voltages of sensors 1..N (V), in header order `v1..vN`.
    pub volts: Vec<f64>,
}

/// Reads a laser CSV file with header `frame,v1,…,vN` (exactly `sensors`
/// voltage columns, in any order; V).
pub fn read_laser_csv(path: &Path, sensors: usize) -> Result<Vec<LaserRow>, LaserError> {
    Ok(read_laser_table(path, sensors)?.rows)
}

/// A laser file read: its rows and the columns it carried besides `frame`
/// and the voltages (a timestamp, say), which are ignored.
#[derive(Clone, Debug)]
pub struct LaserTable {
    /// The rows, in file order.
    pub rows: Vec<LaserRow>,
    /// Columns ignored, in header order.
    pub ignored_columns: Vec<String>,
}

/// [`read_laser_csv`], also naming the columns it ignored. A column `vN`
/// beyond the head's sensors is an error, not an extra: it is a laser the
/// manifest does not describe.
pub fn read_laser_table(path: &Path, sensors: usize) -> Result<LaserTable, LaserError> {
    let names: Vec<String> = (1..=sensors).map(|i| format!("v{i}")).collect();
    let columns: Vec<&str> = names.iter().map(String::as_str).collect();
    let expected = if sensors == 0 {
        "frame".to_string()
    } else {
        format!("frame, v1..v{sensors}")
    };
    let unknown = |c: &str| {
        let voltage =
            c.len() > 1 && c.starts_with(['v', 'V']) && c[1..].bytes().all(|b| b.is_ascii_digit());
        voltage.then(|| format!("unexpected column `{c}` (expected {expected})"))
    };
    let table = table::read(path, &columns, &unknown)?;
    Ok(LaserTable {
        rows: table
            .rows
            .into_iter()
            .map(|r| LaserRow {
                line: r.line,
                frame: r.frame,
                volts: r.values,
            })
            .collect(),
        ignored_columns: table.ignored,
    })
}

/// Heights of one reading of the head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Heights {
    /// Height per sensor (mm); `None` when out of range or not finite.
    pub heights_mm: Vec<Option<f64>>,
    /// Mean height of the sensors (mm); `None` if any sensor is out of
    /// range.
    pub mean_mm: Option<f64>,
    /// Tilt from sensors 1 and 2 (rad), `atan2(h2 − h1, d12)` with `d12`
    /// the horizontal distance between their spots: positive when the head
    /// stands higher above the surface at laser 2 than at laser 1. `None`
    /// with fewer than two sensors or when either is out of range.
    pub tilt_rad: Option<f64>,
    /// Human-readable problems, e.g. `laser L2: 11.3 mm outside its range
    /// 0–10 mm`.
    pub flags: Vec<String>,
}

/// Heights (mm) and tilt (rad) of one reading: `volts[i]` (V) of sensor
/// `specs[i]`.
///
/// The tilt is about the horizontal axis perpendicular to the line joining
/// the spots of lasers 1 and 2; "horizontal" is the flange x–y plane, the
/// lasers measuring along the flange z axis. Its sign: positive when laser 2
/// reads the larger height.
pub fn heights(specs: &[LaserSpec], volts: &[f64]) -> Result<Heights, LaserError> {
    if specs.len() != volts.len() {
        return Err(LaserError::SensorCount {
            expected: specs.len(),
            got: volts.len(),
        });
    }
    let mut flags = Vec::new();
    let heights_mm: Vec<Option<f64>> = specs
        .iter()
        .zip(volts)
        .map(|(s, &v)| {
            let h = s.height_mm(v);
            if !h.is_finite() {
                flags.push(format!("laser {}: reading {v} V is not finite", s.name));
                None
            } else if !s.in_range(h) {
                flags.push(format!(
                    "laser {}: {} mm outside its range {}–{} mm",
                    s.name,
                    short(h),
                    short(s.range_mm[0]),
                    short(s.range_mm[1])
                ));
                None
            } else {
                Some(h)
            }
        })
        .collect();
    let valid: Option<Vec<f64>> = heights_mm.iter().copied().collect();
    let mean_mm = valid
        .filter(|h| !h.is_empty())
        .map(|h| h.iter().sum::<f64>() / h.len() as f64);
    let tilt_rad = match (specs, heights_mm.as_slice()) {
        ([s1, s2, ..], [Some(h1), Some(h2), ..]) => {
            let dx = s2.position_mm[0] - s1.position_mm[0];
            let dy = s2.position_mm[1] - s1.position_mm[1];
            let d = dx.hypot(dy);
            // Spots closer than a micrometre give no usable lever arm.
            if d > 1e-3 {
                Some((h2 - h1).atan2(d))
            } else {
                flags.push(format!(
                    "lasers {} and {}: spots at the same horizontal position, no tilt",
                    s1.name, s2.name
                ));
                None
            }
        }
        _ => None,
    };
    Ok(Heights {
        heights_mm,
        mean_mm,
        tilt_rad,
        flags,
    })
}

/// A number for messages: four decimals, trailing zeros dropped.
fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" | "" => "0".to_string(),
        s => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_custom_sensor_reads_with_its_own_sensitivity_and_noise() {
        let toml = |extra: &str| {
            format!(
                "name = \"K1\"\nmodel = \"custom\"\noffset_mm = 4.0\nrange_mm = [2.0, 6.0]\n\
                 position_mm = [0.0, 25.0, 200.0]\n{extra}"
            )
        };
        let k: LaserSpec = toml::from_str(&toml("mm_per_v = 0.25\nnoise_mm = 0.0003\n")).unwrap();
        k.check().unwrap();
        // 4 mm + 0.25 mm/V · 3 V, and back.
        assert!((k.height_mm(3.0) - 4.75).abs() < 1e-12);
        assert!((volts_for_height(&k, 4.75) - 3.0).abs() < 1e-12);
        assert!((k.sigma_mm() - 0.0003).abs() < 1e-15);
        // Without its sensitivity, or its noise: errors naming the field.
        let no_k: LaserSpec = toml::from_str(&toml("noise_mm = 0.0003\n")).unwrap();
        assert!(no_k.check().unwrap_err().contains("needs mm_per_v"));
        let no_noise: LaserSpec = toml::from_str(&toml("mm_per_v = 0.25\n")).unwrap();
        assert!(no_noise.check().unwrap_err().contains("needs noise_mm"));
        // A preset's sensitivity is fixed.
        let mut preset = spec("L1", LaserModel::M5L10, 1.0, 0.0);
        preset.mm_per_v = Some(0.3);
        let e = preset.check().unwrap_err();
        assert!(e.contains("M5L/10") && e.contains("0.2 mm/V"), "{e}");
    }

    fn spec(name: &str, model: LaserModel, offset_mm: f64, x_mm: f64) -> LaserSpec {
        LaserSpec {
            name: name.to_string(),
            model,
            mm_per_v: None,
            offset_mm,
            range_mm: [0.0, 10.0],
            position_mm: [x_mm, 0.0, 0.0],
            noise_mm: None,
        }
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn volts_to_height_for_both_models() {
        // M5L/10: 2.0 mm + 0.2 mm/V · 3.0 V = 2.6 mm.
        let a = spec("L1", LaserModel::M5L10, 2.0, 0.0);
        assert!(close(a.height_mm(3.0), 2.6, 1e-12));
        // M52L/2: 1.0 mm + 0.5 mm/V · 4.0 V = 3.0 mm.
        let b = spec("L2", LaserModel::M52L2, 1.0, 40.0);
        assert!(close(b.height_mm(4.0), 3.0, 1e-12));
        let h = heights(&[a, b], &[3.0, 4.0]).unwrap();
        assert!(close(h.heights_mm[0].unwrap(), 2.6, 1e-12));
        assert!(close(h.heights_mm[1].unwrap(), 3.0, 1e-12));
        assert!(close(h.mean_mm.unwrap(), 2.8, 1e-12));
        assert!(h.flags.is_empty());
    }

    #[test]
    fn volts_for_height_inverts_height() {
        for model in [LaserModel::M5L10, LaserModel::M52L2] {
            let s = spec("L1", model, -1.25, 0.0);
            for v in [-10.0, -0.3, 0.0, 2.5, 9.75] {
                assert!(close(volts_for_height(&s, s.height_mm(v)), v, 1e-12));
            }
        }
    }

    #[test]
    fn out_of_range_is_flagged_not_used() {
        let a = spec("L1", LaserModel::M5L10, 0.0, 0.0);
        let b = spec("L2", LaserModel::M5L10, 0.0, 40.0);
        // 56.5 V · 0.2 mm/V = 11.3 mm, above the 10 mm range.
        let h = heights(&[a, b], &[5.0, 56.5]).unwrap();
        assert!(close(h.heights_mm[0].unwrap(), 1.0, 1e-12));
        assert_eq!(h.heights_mm[1], None);
        assert_eq!(h.mean_mm, None);
        assert_eq!(h.tilt_rad, None);
        assert_eq!(h.flags, ["laser L2: 11.3 mm outside its range 0–10 mm"]);
        let h = heights(&[spec("L1", LaserModel::M5L10, 0.0, 0.0)], &[f64::NAN]).unwrap();
        assert_eq!(h.heights_mm, [None]);
        assert_eq!(h.flags.len(), 1);
    }

    #[test]
    fn tilt_of_spots_40_mm_apart() {
        let a = spec("L1", LaserModel::M5L10, 0.0, 10.0);
        let mut b = spec("L2", LaserModel::M5L10, 0.0, 0.0);
        // 40 mm apart in the flange x–y plane, z offset ignored.
        b.position_mm = [10.0 + 24.0, 32.0, 7.0];
        let h1 = 5.0;
        let h2 = 5.04;
        let v = [volts_for_height(&a, h1), volts_for_height(&b, h2)];
        let h = heights(&[a.clone(), b.clone()], &v).unwrap();
        let t = h.tilt_rad.unwrap();
        assert!(close(t, 1e-3_f64.atan(), 1e-12), "{t}");
        assert!(close(t, 1e-3, 1e-9));
        // Laser 2 lower: the sign turns.
        let v = [volts_for_height(&a, h2), volts_for_height(&b, h1)];
        assert!(close(
            heights(&[a, b], &v).unwrap().tilt_rad.unwrap(),
            -t,
            1e-12
        ));
    }

    #[test]
    fn counts_must_agree_and_same_spot_gives_no_tilt() {
        let a = spec("L1", LaserModel::M5L10, 0.0, 0.0);
        let e = heights(std::slice::from_ref(&a), &[1.0, 2.0]).unwrap_err();
        assert_eq!(e.to_string(), "2 laser readings for 1 sensors");
        let h = heights(&[a.clone(), a], &[1.0, 2.0]).unwrap();
        assert_eq!(h.tilt_rad, None);
        assert!(h.mean_mm.is_some());
        assert_eq!(h.flags.len(), 1);
    }

    #[test]
    fn spec_reads_from_toml_with_either_model_name() {
        #[derive(Deserialize)]
        struct Head {
            lasers: Vec<LaserSpec>,
        }
        #[derive(Deserialize)]
        struct Manifest {
            head: Head,
        }
        let text = r#"
            [[head.lasers]]
            name = "L1"
            model = "M5L/10"
            offset_mm = 2.0
            range_mm = [0.0, 2.0]
            position_mm = [0.0, -20.0, 0.0]

            [[head.lasers]]
            name = "L2"
            model = "M52L2"
            offset_mm = 1.0
            range_mm = [0.0, 5.0]
            position_mm = [0.0, 20.0, 0.0]
            noise_mm = 0.002
        "#;
        let m: Manifest = toml::from_str(text).unwrap();
        let [a, b] = m.head.lasers.as_slice() else {
            panic!("two lasers expected");
        };
        assert_eq!(a.model, LaserModel::M5L10);
        assert_eq!(b.model, LaserModel::M52L2);
        assert!(close(a.sigma_mm(), 0.0005, 1e-15));
        assert!(close(b.sigma_mm(), 0.002, 1e-15));
        assert!(a.check().is_ok() && b.check().is_ok());
        assert!(toml::to_string(a).unwrap().contains("\"M5L/10\""));
        let bad = text.replace("noise_mm", "noise");
        assert!(toml::from_str::<Manifest>(&bad).is_err());
        let mut c = a.clone();
        c.range_mm = [3.0, 1.0];
        assert!(c.check().unwrap_err().contains("range_mm"));
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(11.3), "11.3");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(-0.00001), "0");
        assert_eq!(short(10.0), "10");
        assert_eq!(short(0.12346), "0.1235");
    }
}
