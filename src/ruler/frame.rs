//! A camera frame as the measurement sees it: one grey level per pixel on
//! one scale for every file format, and where the sensor clipped.
//!
//! Levels are in 8-bit DN whatever the format: a sample is scaled so that
//! the camera's full scale is [`FULL_SCALE_DN`] (255), so that every
//! threshold and contrast reads the same for an 8-, 12- or 16-bit camera
//! and no precision is lost (the samples are `f32`). Colour frames are
//! reduced to luminance with the Rec. 601 weights (0.299, 0.587, 0.114),
//! the weights OpenCV's `cvtColor` uses; alpha is ignored (a frame grabber
//! writes it opaque).
//!
//! A pixel at the full scale is **clipped**: its true level is unknown,
//! anything above the full scale. For colour, a pixel with any channel at
//! full scale is clipped and stored at full scale. Where only the noise
//! reaches the full scale (steel a few DN below it) a clipped sample is
//! short of its true value by a fraction of the noise, and it is kept.
//! Where the level itself is beyond the full scale — over-exposed steel, a
//! specular glint — the clipped pixels come in blocks: a clipped pixel
//! whose eight neighbours are all clipped is **over-exposed** (with noise
//! alone, steel 1.5 σ below full scale gives such a pixel once in 10⁹),
//! and every pixel within [`CLIP_GUARD_PX`] of the over-exposed block's
//! clipped rim is **guarded**: kept out of every fit, since the blur
//! spreads the unknown excess over its neighbours.

use image::{DynamicImage, GrayImage, ImageBuffer, Luma};

use super::FrameError;

/// Full scale of every frame's levels (DN): the camera's largest value.
pub const FULL_SCALE_DN: f32 = 255.0;

/// Pixels within this distance (px, Chebyshev) of an over-exposed block's
/// clipped rim are guarded: a saturated glint's halo under a σ = 1.5 px
/// blur falls below 0.2 DN three pixels beyond its clipped area.
pub const CLIP_GUARD_PX: usize = 3;

/// Rec. 601 luminance weights of red, green and blue.
const LUMA_WEIGHTS: [f32; 3] = [0.299, 0.587, 0.114];

/// Bit depths a camera may declare: 8-bit up to 16-bit samples.
pub const BIT_DEPTHS: std::ops::RangeInclusive<u8> = 8..=16;

/// A frame's grey levels (8-bit DN, row-major) and its clipped pixels.
#[derive(Clone, Debug)]
pub struct Frame {
    width: u32,
    height: u32,
    dn: Vec<f32>,
    /// Guarded pixels (over-exposed or near an over-exposed block); `None`
    /// when no pixel is over-exposed, so that clean frames pay nothing.
    guard: Option<Vec<bool>>,
    clipped: usize,
}

impl Frame {
    /// An 8-bit grey frame (the frame grabber's format).
    pub fn from_gray8(img: &GrayImage) -> Frame {
        let raw = img.as_raw();
        let dn = raw.iter().map(|&v| f32::from(v)).collect();
        // Counted on the bytes, in byte sums over 255-byte chunks (which
        // cannot overflow): vector code, a quarter of the memory traffic.
        let clipped: usize = raw
            .chunks(255)
            .map(|c| usize::from(c.iter().map(|&v| u8::from(v == u8::MAX)).sum::<u8>()))
            .sum();
        Frame::with_clipped(img.width(), img.height(), dn, clipped)
    }

    /// A decoded image of any supported format. `bit_depth` is the
    /// camera's (its values are `0 ..= 2^bit_depth − 1` in a 16-bit file);
    /// `None`: the file's own depth. An 8-bit file's full scale is 255.
    pub fn from_image(img: DynamicImage, bit_depth: Option<u8>) -> Result<Frame, FrameError> {
        let depth16 = match bit_depth {
            None => 16,
            Some(b) if BIT_DEPTHS.contains(&b) => b,
            Some(b) => {
                return Err(FrameError::PixelFormat(format!(
                    "the camera's bit_depth {b} is outside {}..={}",
                    BIT_DEPTHS.start(),
                    BIT_DEPTHS.end()
                )));
            }
        };
        let full16 = ((1u32 << depth16) - 1) as f32;
        let (w, h) = (img.width(), img.height());
        let check16 = |max: u16| {
            if f32::from(max) > full16 {
                Err(FrameError::PixelFormat(format!(
                    "a sample of {max} is above the {depth16}-bit camera's full scale {full16} \
                     (camera bit_depth)"
                )))
            } else {
                Ok(())
            }
        };
        let dn = match img {
            DynamicImage::ImageLuma8(g) => return Ok(Frame::from_gray8(&g)),
            DynamicImage::ImageLumaA8(g) => scaled(g.pixels().map(|p| [p.0[0]; 3]), 255.0),
            DynamicImage::ImageRgb8(g) => scaled(g.pixels().map(|p| p.0), 255.0),
            DynamicImage::ImageRgba8(g) => {
                scaled(g.pixels().map(|p| [p.0[0], p.0[1], p.0[2]]), 255.0)
            }
            DynamicImage::ImageLuma16(g) => {
                check16(g.as_raw().iter().copied().max().unwrap_or(0))?;
                scaled(g.pixels().map(|p| [p.0[0]; 3]), full16)
            }
            DynamicImage::ImageLumaA16(g) => {
                check16(g.pixels().map(|p| p.0[0]).max().unwrap_or(0))?;
                scaled(g.pixels().map(|p| [p.0[0]; 3]), full16)
            }
            DynamicImage::ImageRgb16(g) => {
                check16(g.as_raw().iter().copied().max().unwrap_or(0))?;
                scaled(g.pixels().map(|p| p.0), full16)
            }
            DynamicImage::ImageRgba16(g) => {
                check16(
                    g.pixels()
                        .flat_map(|p| [p.0[0], p.0[1], p.0[2]])
                        .max()
                        .unwrap_or(0),
                )?;
                scaled(g.pixels().map(|p| [p.0[0], p.0[1], p.0[2]]), full16)
            }
            other => {
                return Err(FrameError::PixelFormat(format!(
                    "{:?} (expected integer grey, RGB or RGBA samples)",
                    other.color()
                )));
            }
        };
        Ok(Frame::new(w, h, dn))
    }

    fn new(width: u32, height: u32, dn: Vec<f32>) -> Frame {
        let clipped = dn.iter().filter(|&&v| v >= FULL_SCALE_DN).count();
        Frame::with_clipped(width, height, dn, clipped)
    }

    fn with_clipped(width: u32, height: u32, dn: Vec<f32>, clipped: usize) -> Frame {
        let guard = if clipped > 0 {
            guard_mask(width as usize, height as usize, &dn)
        } else {
            None
        };
        Frame {
            width,
            height,
            dn,
            guard,
            clipped,
        }
    }

    /// Width (px).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height (px).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The levels, row-major (8-bit DN).
    pub fn dn(&self) -> &[f32] {
        &self.dn
    }

    /// The level of pixel (i, j) (8-bit DN); `None` outside.
    pub fn get(&self, i: u32, j: u32) -> Option<f32> {
        (i < self.width && j < self.height).then(|| self.dn[(j * self.width + i) as usize])
    }

    /// Whether pixel index `k` (row-major) is over-exposed or near an
    /// over-exposed block, so that its level says nothing reliable.
    #[inline]
    pub fn guarded(&self, k: usize) -> bool {
        self.guard.as_ref().is_some_and(|g| g[k])
    }

    /// Fraction of the frame's pixels at full scale.
    pub fn clipped_fraction(&self) -> f64 {
        self.clipped as f64 / self.dn.len().max(1) as f64
    }

    /// The frame rounded to 8 bits (for overlays and the OpenCV reference).
    pub fn to_gray8(&self) -> GrayImage {
        let px = self.dn.iter().map(|&v| v.round().clamp(0.0, 255.0) as u8);
        ImageBuffer::<Luma<u8>, Vec<u8>>::from_vec(self.width, self.height, px.collect())
            .unwrap_or_else(|| GrayImage::new(self.width, self.height))
    }
}

/// Luminance of RGB samples with full scale `full`, in 8-bit DN; a pixel
/// with any channel at full scale is clipped and kept at full scale.
fn scaled<T: Into<f32> + Copy>(pixels: impl Iterator<Item = [T; 3]>, full: f32) -> Vec<f32> {
    let k = FULL_SCALE_DN / full;
    pixels
        .map(|p| {
            let c = p.map(Into::into);
            if c.iter().any(|&v| v >= full) {
                FULL_SCALE_DN
            } else {
                let y: f32 = c.iter().zip(LUMA_WEIGHTS).map(|(v, w)| v * w).sum();
                (y * k).min(FULL_SCALE_DN)
            }
        })
        .collect()
}

/// The over-exposed pixels (clipped, with all eight neighbours clipped)
/// dilated by [`CLIP_GUARD_PX`] + 1, a separable square max: the + 1
/// reaches from an over-exposed pixel to the clipped rim around it.
/// `None` when no pixel is over-exposed.
fn guard_mask(w: usize, h: usize, dn: &[f32]) -> Option<Vec<bool>> {
    let clipped = |i: usize, j: usize| dn[j * w + i] >= FULL_SCALE_DN;
    let mut core = vec![false; w * h];
    let mut any = false;
    for j in 1..h.saturating_sub(1) {
        for i in 1..w.saturating_sub(1) {
            let all = (j - 1..=j + 1).all(|jj| (i - 1..=i + 1).all(|ii| clipped(ii, jj)));
            core[j * w + i] = all;
            any |= all;
        }
    }
    if !any {
        return None;
    }
    let r = CLIP_GUARD_PX + 1;
    let mut rows = vec![false; w * h];
    for j in 0..h {
        for i in 0..w {
            if core[j * w + i] {
                let (a, b) = (i.saturating_sub(r), (i + r).min(w - 1));
                rows[j * w + a..=j * w + b]
                    .iter_mut()
                    .for_each(|g| *g = true);
            }
        }
    }
    let mut out = vec![false; w * h];
    for j in 0..h {
        for i in 0..w {
            if rows[j * w + i] {
                for jj in j.saturating_sub(r)..=(j + r).min(h - 1) {
                    out[jj * w + i] = true;
                }
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage};

    #[test]
    fn sixteen_bit_scaled_to_8_bit_dn_without_rounding() {
        let g = ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(20, 20, |x, _| Luma([x as u16 * 100]));
        let f = Frame::from_image(DynamicImage::ImageLuma16(g), Some(12)).unwrap();
        // 100 of a 12-bit full scale of 4095 is 6.2271… DN.
        let want = 100.0 * 255.0 / 4095.0;
        assert!((f.get(1, 0).unwrap() - want).abs() < 1e-5);
        assert!(f.clipped_fraction().abs() < 1e-12);
    }

    #[test]
    fn sample_above_the_camera_depth_is_an_error() {
        let g = ImageBuffer::<Luma<u16>, Vec<u16>>::from_pixel(20, 20, Luma([5000]));
        let e = Frame::from_image(DynamicImage::ImageLuma16(g), Some(12)).unwrap_err();
        assert!(e.to_string().contains("4095"), "{e}");
    }

    #[test]
    fn rgb_is_rec601_luma_and_any_full_channel_clips() {
        let mut img = RgbImage::from_pixel(30, 30, Rgb([100, 150, 200]));
        img.put_pixel(3, 3, Rgb([255, 0, 0]));
        let f = Frame::from_image(DynamicImage::ImageRgb8(img.clone()), None).unwrap();
        let want = 0.299 * 100.0 + 0.587 * 150.0 + 0.114 * 200.0;
        assert!((f.get(0, 0).unwrap() - want).abs() < 1e-4);
        assert!((f.get(3, 3).unwrap() - FULL_SCALE_DN).abs() < 1e-6);
        // One clipped pixel is noise reaching full scale: kept.
        assert!((0..900).all(|k| !f.guarded(k)));
        // A 3 × 3 block is over-exposed: guarded to CLIP_GUARD_PX around it.
        for j in 14..17 {
            for i in 14..17 {
                img.put_pixel(i, j, Rgb([0, 255, 0]));
            }
        }
        let f = Frame::from_image(DynamicImage::ImageRgb8(img), None).unwrap();
        let k = |i: u32, j: u32| (j * 30 + i) as usize;
        assert!(f.guarded(k(15, 15)) && f.guarded(k(19, 11)) && f.guarded(k(11, 19)));
        assert!(!f.guarded(k(20, 15)) && !f.guarded(k(15, 10)) && !f.guarded(k(3, 3)));
    }
}
