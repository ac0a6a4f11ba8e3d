//! Bad frames give typed errors, never a panic.

use image::{GrayImage, ImageBuffer, Luma};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::batch::load_frame;
use straightedge::ruler::{FrameError, measure};
use straightedge::synth::ruler::{RulerScene, render};

fn camera() -> Camera {
    Camera::default()
}

fn measure_img(img: &GrayImage) -> Result<(), FrameError> {
    measure(img, &camera(), &RulerSpec::default()).map(|_| ())
}

#[test]
fn blank_and_saturated_frames() {
    let blank = GrayImage::from_pixel(752, 582, Luma([128]));
    assert!(matches!(measure_img(&blank), Err(FrameError::Blank(_))));
    let white = GrayImage::from_pixel(752, 582, Luma([255]));
    assert!(matches!(measure_img(&white), Err(FrameError::Saturated(_))));
}

#[test]
fn pure_noise_has_no_edge() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..5 {
        let img = GrayImage::from_fn(752, 582, |_, _| Luma([rng.random_range(0..=255u8)]));
        let r = measure_img(&img);
        assert!(
            matches!(r, Err(FrameError::NoEdge(_)) | Err(FrameError::NoMarks(_))),
            "{r:?}"
        );
    }
    // Smooth noise: blobs of 8 × 8 px.
    let cells: Vec<u8> = (0..(95 * 73))
        .map(|_| rng.random_range(0..=255u8))
        .collect();
    let img = GrayImage::from_fn(752, 582, |x, y| {
        Luma([cells[(y / 8 * 95 + x / 8) as usize]])
    });
    let r = measure_img(&img);
    assert!(r.is_err(), "{r:?}");
}

#[test]
fn a_ruler_without_marks_and_a_view_without_an_edge() {
    let cam = camera();
    let ruler = RulerSpec::default();
    let mut s = RulerScene::centred(&cam);
    s.mark_dn = s.ruler_dn; // marks invisible
    let (img, _) = render(&cam, &ruler, &s).unwrap();
    assert!(matches!(measure_img(&img), Err(FrameError::NoMarks(_))));
    // The edge 8 mm outside the view: ruler surface only.
    let mut s = RulerScene::centred(&cam);
    s.intersection_px = [376.0, -2000.0];
    let (img, _) = render(&cam, &ruler, &s).unwrap();
    let r = measure_img(&img);
    assert!(
        matches!(r, Err(FrameError::NoEdge(_)) | Err(FrameError::Blank(_))),
        "{r:?}"
    );
    // Background only.
    s.intersection_px = [376.0, 3000.0];
    let (img, _) = render(&cam, &ruler, &s).unwrap();
    let r = measure_img(&img);
    assert!(
        matches!(r, Err(FrameError::NoEdge(_)) | Err(FrameError::Blank(_))),
        "{r:?}"
    );
}

#[test]
fn structured_garbage_never_panics() {
    let patterns: Vec<GrayImage> = vec![
        GrayImage::from_fn(752, 582, |x, y| {
            Luma([if (x / 40 + y / 40) % 2 == 0 { 30 } else { 220 }])
        }),
        GrayImage::from_fn(752, 582, |x, _| Luma([(x / 3) as u8])),
        GrayImage::from_fn(752, 582, |x, _| {
            Luma([if (300..320).contains(&x) { 200 } else { 20 }])
        }),
        GrayImage::from_fn(752, 582, |_, y| Luma([if y > 290 { 200 } else { 20 }])),
        GrayImage::from_fn(752, 582, |x, y| {
            Luma([if x < 2 || y < 2 { 255 } else { 0 }])
        }),
    ];
    for (i, img) in patterns.iter().enumerate() {
        // Any outcome but a panic; an edge with no marks must say so.
        let r = measure_img(img);
        if i == 3 {
            assert!(matches!(r, Err(FrameError::NoMarks(_))), "{r:?}");
        }
    }
}

#[test]
fn wrong_size_samples_beyond_the_bit_depth_and_damaged_files() {
    let small = GrayImage::from_pixel(640, 480, Luma([100]));
    assert!(matches!(
        measure_img(&small),
        Err(FrameError::WrongSize {
            expected: [752, 582],
            got: [640, 480]
        })
    ));
    let dir = tempfile::tempdir().unwrap();
    // A 16-bit frame whose samples exceed the camera's declared depth.
    let camera12 = Camera {
        bit_depth: Some(12),
        ..Camera::default()
    };
    let p16 = dir.path().join("deep.png");
    ImageBuffer::<Luma<u16>, Vec<u16>>::from_pixel(752, 582, Luma([5000]))
        .save(&p16)
        .unwrap();
    let e = load_frame(&p16, &camera12).unwrap_err();
    assert!(matches!(e, FrameError::PixelFormat(_)));
    assert!(e.to_string().contains("4095"), "{e}");
    // A PNG cut short, and a text file named .png.
    let good = dir.path().join("good.png");
    GrayImage::from_pixel(752, 582, Luma([7]))
        .save(&good)
        .unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.png");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    assert!(matches!(
        load_frame(&cut, &camera()),
        Err(FrameError::Decode(_))
    ));
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    assert!(matches!(
        load_frame(&text, &camera()),
        Err(FrameError::Decode(_))
    ));
    assert!(matches!(
        load_frame(&dir.path().join("missing.png"), &camera()),
        Err(FrameError::Decode(_))
    ));
    // PGM and BMP are read too.
    let pgm = dir.path().join("f.pgm");
    GrayImage::from_pixel(752, 582, Luma([9]))
        .save(&pgm)
        .unwrap();
    assert!(load_frame(&pgm, &camera()).is_ok());
}

#[test]
fn unusable_camera_and_ruler_descriptions_are_errors() {
    // A camera that declares a 16 × 1 sensor, with a matching image.
    let cam = Camera {
        size_px: [16, 1],
        ..Camera::default()
    };
    let img = GrayImage::from_fn(16, 1, |x, _| Luma([if x < 8 { 200 } else { 10 }]));
    assert!(matches!(
        measure(&img, &cam, &RulerSpec::default()),
        Err(FrameError::Setup(_))
    ));
    let bad_ruler = RulerSpec {
        pitch_mm: 0.0,
        ..RulerSpec::default()
    };
    let frame = GrayImage::from_pixel(752, 582, Luma([100]));
    assert!(matches!(
        measure(&frame, &camera(), &bad_ruler),
        Err(FrameError::Setup(_))
    ));
    // The renderer refuses them too, and a disk below a fine cell is no blur.
    let s = RulerScene::centred(&camera());
    assert!(render(&camera(), &bad_ruler, &s).is_err());
    let mut tiny = s.clone();
    tiny.psf = straightedge::synth::ruler::Psf::Disk { radius_um: 0.01 };
    let (img, _) = render(&camera(), &RulerSpec::default(), &tiny).unwrap();
    assert!(img.pixels().any(|p| p[0] > 100), "not a black frame");
}

#[test]
fn alternating_columns_are_not_blank() {
    let img = GrayImage::from_fn(752, 582, |x, _| Luma([if x % 2 == 0 { 0 } else { 200 }]));
    assert!(!matches!(measure_img(&img), Err(FrameError::Blank(_))));
}
