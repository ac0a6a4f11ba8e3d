//! Every common frame format gives the measurement of the 8-bit grey
//! original: 8- and 16-bit grey PNG and TIFF, RGB and RGBA, BMP, PGM; a
//! 16-bit frame's full scale is the camera's bit depth.

use image::{DynamicImage, GrayImage, ImageBuffer, Luma, Rgb, RgbImage, Rgba, RgbaImage};

use straightedge::optics::{Camera, RulerSpec};
use straightedge::ruler::batch::load_frame;
use straightedge::ruler::{FrameError, FrameMeasurement, measure, measure_frame};
use straightedge::synth::ruler::{RulerScene, render};

fn scene(camera: &Camera) -> RulerScene {
    let mut s = RulerScene::centred(camera);
    s.angle_deg = 17.0;
    s.intersection_px = [381.3, 287.6];
    s.seed = 11;
    s
}

/// The 8-bit grey frame written in `format`, read back and measured.
fn via_file(
    dir: &std::path::Path,
    name: &str,
    img: DynamicImage,
    camera: &Camera,
) -> Result<FrameMeasurement, FrameError> {
    let path = dir.join(name);
    img.save(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    let frame = load_frame(&path, camera)?;
    measure_frame(&frame, camera, &RulerSpec::default())
}

fn deep(g: &GrayImage, scale: u16) -> ImageBuffer<Luma<u16>, Vec<u16>> {
    ImageBuffer::from_fn(g.width(), g.height(), |x, y| {
        Luma([u16::from(g.get_pixel(x, y).0[0]) * scale])
    })
}

#[test]
fn every_format_gives_the_8_bit_measurement() {
    let camera = Camera::default();
    let (g, truth) = render(&camera, &RulerSpec::default(), &scene(&camera)).unwrap();
    let reference = measure(&g, &camera, &RulerSpec::default()).unwrap();
    let err = [0, 1].map(|i| reference.intersection_px[i] - truth.intersection_px[i]);
    assert!(err[0].hypot(err[1]) < 0.05, "{err:?}");
    let dir = tempfile::tempdir().unwrap();
    let rgb = RgbImage::from_fn(g.width(), g.height(), |x, y| {
        let v = g.get_pixel(x, y).0[0];
        Rgb([v, v, v])
    });
    let rgba = RgbaImage::from_fn(g.width(), g.height(), |x, y| {
        let v = g.get_pixel(x, y).0[0];
        Rgba([v, v, v, 255])
    });
    // 16-bit: 257 × an 8-bit value is the same fraction of 65535.
    let cases: Vec<(&str, DynamicImage)> = vec![
        ("grey8.png", DynamicImage::ImageLuma8(g.clone())),
        ("grey8.tif", DynamicImage::ImageLuma8(g.clone())),
        ("grey8.bmp", DynamicImage::ImageLuma8(g.clone())),
        ("grey8.pgm", DynamicImage::ImageLuma8(g.clone())),
        ("grey16.png", DynamicImage::ImageLuma16(deep(&g, 257))),
        ("grey16.tif", DynamicImage::ImageLuma16(deep(&g, 257))),
        ("rgb8.png", DynamicImage::ImageRgb8(rgb.clone())),
        ("rgb8.bmp", DynamicImage::ImageRgb8(rgb)),
        ("rgba8.png", DynamicImage::ImageRgba8(rgba)),
    ];
    for (name, img) in cases {
        let m = via_file(dir.path(), name, img, &camera).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Grey formats are exact; luminance weights sum to 1 within f32.
        for i in 0..2 {
            let d = (m.intersection_px[i] - reference.intersection_px[i]).abs();
            assert!(d < 1e-4, "{name}: axis {i} differs by {d} px");
        }
    }
}

#[test]
fn a_12_bit_camera_saturates_at_4095() {
    // Over-exposed steel: clipped at 255 in the 8-bit original, written as
    // 12-bit values (× 4095/255 is not an integer, so scale 16 = 4080 for
    // 255 and set the clipped pixels to 4095 as the camera would).
    let camera = Camera::default();
    let mut s = scene(&camera);
    s.ruler_dn = 300.0;
    s.intersection_px = [381.3, 400.2];
    let (g, _) = render(&camera, &RulerSpec::default(), &s).unwrap();
    let clipped = g.pixels().filter(|p| p.0[0] == 255).count();
    assert!(clipped > 10_000, "the steel is not over-exposed: {clipped}");
    let twelve = ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(g.width(), g.height(), |x, y| {
        let v = g.get_pixel(x, y).0[0];
        Luma([if v == 255 { 4095 } else { u16::from(v) * 16 }])
    });
    let dir = tempfile::tempdir().unwrap();
    let camera12 = Camera {
        bit_depth: Some(12),
        ..Camera::default()
    };
    // With the camera's depth the clipped steel is seen and refused.
    let e = via_file(
        dir.path(),
        "c12.png",
        DynamicImage::ImageLuma16(twelve.clone()),
        &camera12,
    )
    .unwrap_err();
    assert!(matches!(e, FrameError::Clipped { .. }), "{e}");
    // Read as a 16-bit camera, 4095 is a sixteenth of full scale: nothing
    // is clipped, the frame is a dim one.
    let frame = {
        let path = dir.path().join("c16.png");
        DynamicImage::ImageLuma16(twelve).save(&path).unwrap();
        load_frame(&path, &camera).unwrap()
    };
    assert!(frame.clipped_fraction().abs() < 1e-12);
}
