//! The artifacts a real camera and ruler give, as seeded scenes on the
//! regression set's frames ([`SceneRanges::default`]): the centre
//! graduation cut, faded or missing, dust, scratches, glints,
//! over-exposure, JPEG, interlace, lens distortion, and the background
//! beside the ruler in every order of the grey levels ([`draw_levels`]). Each scene keeps its truth; `tests/ruler_artifacts.rs`
//! measures a set per artifact and docs/MEASUREMENT.md tables the results.

use image::GrayImage;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::ruler::{FadedMark, Glint, Interlace, RulerScene, SceneRanges, random_scene};
use super::stains::{Scratch, Speck};
use crate::optics::{Camera, Distortion, RulerSpec};

/// What is done to a regression frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Artifact {
    /// Nothing: the regression set itself.
    Clean,
    /// Nothing done, but the image centre's foot anywhere between two
    /// graduations and the edge anywhere within 150 µm of the centre.
    AnyPhase,
    /// The nearest graduation cut by the image border to a stub of
    /// 0–100 px, any angle.
    CentreStub,
    /// The nearest graduation drawn with a third of its contrast.
    CentreFaded,
    /// The nearest graduation not drawn (a ruler defect).
    CentreMissing,
    /// Faded, with both neighbours in the view.
    FadedBetweenNeighbours,
    /// Missing, with both neighbours in the view.
    MissingBetweenNeighbours,
    /// 20–60 specks of dust of radius 0.5–4 px passing 20–80 % of the
    /// light, anywhere.
    Dust,
    /// 3–8 scratches 0.3–1.5 px wide, 20–400 px long, darker or brighter
    /// by up to 40 %, anywhere.
    Scratches,
    /// 4–10 specular glints of σ 0.8–2.5 px and 80–1500 DN, half of them
    /// on the steel within 40 px of the edge or the centre mark.
    Glints,
    /// Steel 230–300 DN under a 10 %/mm illumination gradient: part of the
    /// steel clipped in most frames, most of it in some.
    OverExposed,
    /// The regression frame saved as a JPEG of quality 75–95 (8 × 8 block
    /// artifacts, ringing at the edges) and read back.
    Jpeg,
    /// An interlaced (CCIR) frame whose fields are 0.1–0.5 px apart in a
    /// random direction.
    Interlace,
    /// A lens whose radial distortion moves the corners by 0.5–1 px
    /// (barrel or pincushion), its coefficients in the camera file.
    Distortion,
    /// The background beside the ruler between the marks and the steel
    /// ([`LevelOrder::Between`]).
    BackgroundBetween,
    /// The background beside the ruler brighter than the steel
    /// ([`LevelOrder::Brighter`]).
    BackgroundBrighter,
}

/// Where the background beside the ruler lies among the three grey
/// levels; the marks are always darker than the steel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelOrder {
    /// Background darker than the marks.
    Darker,
    /// Background within [`EQUAL_WITHIN_DN`] of the marks.
    Equal,
    /// Background between the marks and the steel.
    Between,
    /// Background brighter than the steel (a lit table, a white card).
    Brighter,
}

/// Steel levels drawn by [`draw_levels`] (DN).
pub const STEEL_DN: [f64; 2] = [120.0, 250.0];

/// Least contrast of the marks against the steel, and of the edge
/// (|steel − background|), drawn by [`draw_levels`] (DN).
pub const MIN_CONTRAST_DN: f64 = 40.0;

/// Darkest level drawn (DN): a camera's black level, five noise σ above
/// 0, so that the 8-bit rounding does not clip the noise (a level at 0
/// clips half of it and biases the edge by several times its bound).
pub const FLOOR_DN: f64 = 10.0;

/// Brightest level drawn (DN): a brighter background stays below the
/// 8-bit full scale, noise included.
pub const CEILING_DN: f64 = 250.0;

/// Largest difference between background and marks in the `Equal` order (DN).
pub const EQUAL_WITHIN_DN: f64 = 5.0;

/// Draws the steel, mark and background levels of `s` in the given order
/// (seeded by the scene's seed): steel 120–250 DN (up to 210 DN when the
/// background is brighter); marks from [`FLOOR_DN`] up to
/// [`MIN_CONTRAST_DN`] below the steel; the background from [`FLOOR_DN`]
/// up to 40 DN below the steel, or from 40 DN above it up to
/// [`CEILING_DN`].
pub fn draw_levels(order: LevelOrder, s: &mut RulerScene) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x001e_7e15);
    // A brighter background needs room above the steel.
    let steel_top = match order {
        LevelOrder::Brighter => CEILING_DN - MIN_CONTRAST_DN,
        _ => STEEL_DN[1],
    };
    let steel = rng.random_range(STEEL_DN[0]..steel_top);
    let top = steel - MIN_CONTRAST_DN;
    let mark = rng.random_range(FLOOR_DN..top);
    let background = match order {
        LevelOrder::Darker => rng.random_range(FLOOR_DN..mark.max(FLOOR_DN + 1.0)),
        LevelOrder::Equal => {
            let d = rng.random_range(-EQUAL_WITHIN_DN..EQUAL_WITHIN_DN);
            (mark + d).clamp(FLOOR_DN, top)
        }
        LevelOrder::Between => rng.random_range(mark..top),
        LevelOrder::Brighter => rng.random_range(steel + MIN_CONTRAST_DN..CEILING_DN),
    };
    s.ruler_dn = steel;
    s.mark_dn = mark;
    s.background_dn = background;
}

impl Artifact {
    /// Every artifact, in table order.
    pub const ALL: [Artifact; 16] = [
        Artifact::Clean,
        Artifact::AnyPhase,
        Artifact::CentreStub,
        Artifact::CentreFaded,
        Artifact::CentreMissing,
        Artifact::FadedBetweenNeighbours,
        Artifact::MissingBetweenNeighbours,
        Artifact::Dust,
        Artifact::Scratches,
        Artifact::Glints,
        Artifact::OverExposed,
        Artifact::Jpeg,
        Artifact::Interlace,
        Artifact::Distortion,
        Artifact::BackgroundBetween,
        Artifact::BackgroundBrighter,
    ];

    /// Whether the nearest graduation is made unmeasurable or doubtful on
    /// purpose: such frames may fail (with a typed error), never report a
    /// neighbour.
    pub fn attacks_centre_mark(self) -> bool {
        matches!(
            self,
            Artifact::CentreStub
                | Artifact::CentreFaded
                | Artifact::CentreMissing
                | Artifact::FadedBetweenNeighbours
                | Artifact::MissingBetweenNeighbours
        )
    }
}

/// The regression frame `seed` with `artifact`.
pub fn scene(camera: &Camera, ruler: &RulerSpec, artifact: Artifact, seed: u64) -> RulerScene {
    let mut s = random_scene(camera, &SceneRanges::default(), seed);
    match artifact {
        Artifact::Clean | Artifact::Jpeg | Artifact::Distortion => {}
        Artifact::Interlace => {
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x1a7e_71ac);
            let (r, phi) = (
                rng.random_range(0.1..0.5),
                rng.random_range(0.0..std::f64::consts::TAU),
            );
            s.interlace = Some(Interlace {
                field_offset_px: [r * phi.cos(), r * phi.sin()],
            });
        }
        Artifact::BackgroundBetween => draw_levels(LevelOrder::Between, &mut s),
        Artifact::BackgroundBrighter => draw_levels(LevelOrder::Brighter, &mut s),
        Artifact::Dust => dust(camera, &mut s),
        Artifact::Scratches => scratches(camera, &mut s),
        Artifact::Glints => glints(camera, &mut s),
        Artifact::OverExposed => {
            let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x0061_1175);
            s.ruler_dn = rng.random_range(230.0..300.0);
            let g: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            s.gradient_per_mm = [0.1 * g.cos(), 0.1 * g.sin()];
        }
        _ => centre_mark(camera, ruler, artifact, &mut s),
    }
    s
}

/// Cuts, fades or removes the nearest graduation.
fn centre_mark(camera: &Camera, ruler: &RulerSpec, artifact: Artifact, s: &mut RulerScene) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x1de7_1f1e);
    let pitch = ruler.pitch_mm * 1000.0;
    let between = matches!(
        artifact,
        Artifact::FadedBetweenNeighbours | Artifact::MissingBetweenNeighbours
    );
    if between {
        // Within 30° of the rows, either way round: both neighbours' feet
        // in the view.
        s.angle_deg =
            rng.random_range(-30.0..30.0) + if rng.random_bool(0.5) { 180.0 } else { 0.0 };
    }
    let from_centre = if between { 200.0 } else { 0.5 * pitch };
    let from_centre_um = rng.random_range(-from_centre..from_centre);
    if artifact == Artifact::CentreStub {
        let stub_px = rng.random_range(0.0..100.0);
        // A stub of at most 100 px leaves the edge short of the centre.
        let _ = s.cut_centre_mark(camera, stub_px, 0.9 * from_centre_um);
        return;
    }
    // The image centre's foot `from_centre_um` before the scene's mark 0,
    // the edge within 150 µm of the centre.
    let theta = s.angle_deg.to_radians();
    let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
    let d = rng.random_range(-150.0..150.0);
    let [fw, fh] = camera.field_um();
    let p0 = [
        fw / 2.0 + from_centre_um * t[0] + d * n[0],
        fh / 2.0 + from_centre_um * t[1] + d * n[1],
    ];
    s.intersection_px = camera.to_px(p0[0], p0[1]);
    let k = s.nearest(camera, ruler).k;
    match artifact {
        Artifact::CentreFaded | Artifact::FadedBetweenNeighbours => {
            s.faded_marks = vec![FadedMark {
                k,
                contrast: 1.0 / 3.0,
            }]
        }
        Artifact::CentreMissing | Artifact::MissingBetweenNeighbours => s.missing_marks = vec![k],
        _ => {}
    }
}

/// A uniform point in the view (px).
fn anywhere(camera: &Camera, rng: &mut ChaCha8Rng) -> [f64; 2] {
    [
        rng.random_range(0.0..camera.size_px[0] as f64),
        rng.random_range(0.0..camera.size_px[1] as f64),
    ]
}

fn dust(camera: &Camera, s: &mut RulerScene) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x00d0_57ed);
    for _ in 0..rng.random_range(20..=60) {
        s.specks.push(Speck {
            at_px: anywhere(camera, &mut rng),
            radius_px: rng.random_range(0.5..4.0),
            transmission: rng.random_range(0.2..0.8),
        });
    }
}

fn scratches(camera: &Camera, s: &mut RulerScene) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x05c2_a7c4);
    for _ in 0..rng.random_range(3..=8) {
        let from_px = anywhere(camera, &mut rng);
        let (len, dir) = (
            rng.random_range(20.0..400.0),
            rng.random_range(0.0..std::f64::consts::TAU),
        );
        s.scratches.push(Scratch {
            from_px,
            to_px: [from_px[0] + len * dir.cos(), from_px[1] + len * dir.sin()],
            width_px: rng.random_range(0.3..1.5),
            gain: if rng.random_bool(0.5) {
                rng.random_range(0.6..0.9)
            } else {
                rng.random_range(1.1..1.4)
            },
        });
    }
}

fn glints(camera: &Camera, s: &mut RulerScene) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x0061_1175);
    let theta = s.angle_deg.to_radians();
    let (t, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
    let [pw, ph] = camera.pixel_um();
    // n and t in px per µm step: the pixels are not square.
    let (tn, nn) = ([t[0] / pw, t[1] / ph], [n[0] / pw, n[1] / ph]);
    let p0 = s.intersection_px;
    for k in 0..rng.random_range(4..=10) {
        let at_px = if k % 2 == 0 {
            // On the steel near the edge or beside the centre mark.
            let along = rng.random_range(-250.0..250.0);
            let depth = rng.random_range(20.0..170.0);
            [
                p0[0] + along * tn[0] + depth * nn[0],
                p0[1] + along * tn[1] + depth * nn[1],
            ]
        } else {
            anywhere(camera, &mut rng)
        };
        s.glints.push(Glint {
            at_px,
            sigma_px: rng.random_range(0.8..2.5),
            peak_dn: rng.random_range(80.0..1500.0),
        });
    }
}

/// The rendered frame as the camera's file gives it: for [`Artifact::Jpeg`]
/// encoded and decoded at a seeded quality, otherwise as it is.
pub fn recorded(artifact: Artifact, img: GrayImage, seed: u64) -> Result<GrayImage, String> {
    if artifact != Artifact::Jpeg {
        return Ok(img);
    }
    let quality = ChaCha8Rng::seed_from_u64(seed ^ 0x0000_1be9).random_range(75..=95);
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality)
        .encode_image(&img)
        .map_err(|e| e.to_string())?;
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .map(|d| d.to_luma8())
        .map_err(|e| e.to_string())
}

/// The camera frame `seed` is taken with: for [`Artifact::Distortion`]
/// `base` with a radial distortion about the sensor's middle that moves
/// the farthest corner by 0.5–1 px, barrel or pincushion; otherwise `base`.
pub fn camera(artifact: Artifact, base: &Camera, seed: u64) -> Camera {
    if artifact != Artifact::Distortion {
        return base.clone();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0d15_7047);
    let shift_px = rng.random_range(0.5..1.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    // The model is linear in k1 at a fixed camera matrix: scale a unit k1
    // to the corner shift wanted.
    let unit = Distortion::centred(base.size_px, base.cell_um, 1.0);
    let [w, h] = base.size_px.map(f64::from);
    let corner = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
        .into_iter()
        .map(|c| {
            let d = unit.distort_px(c);
            (d[0] - c[0]).hypot(d[1] - c[1])
        })
        .fold(0.0, f64::max);
    Camera {
        distortion: Some(Distortion::centred(
            base.size_px,
            base.cell_um,
            shift_px / corner,
        )),
        ..base.clone()
    }
}
