//! Frames to pixel values as Hugging Face's SigLIP image processor makes them: the image
//! squashed (not cropped) to the tower's square resolution with bicubic resampling, then
//! `(x / 255 - 0.5) / 0.5` per channel. candle's own example crops instead, which a
//! checkpoint was not trained on.
//!
//! The resampler is `image`'s Catmull-Rom (the bicubic kernel with a = -0.5, widened when
//! shrinking, as PIL's is). PIL rounds to 8 bits between its horizontal and vertical
//! passes and this does not, so values can differ by a grey level or two (the fixture
//! test bounds it).

use candle_core::{Device, Result, Tensor};
use image::RgbImage;
use image::imageops::{FilterType, resize};

/// `image` as pixel values `(3, size, size)`, in `[-1, 1]`.
///
/// # Errors
/// Candle's.
pub fn pixel_values(image: &RgbImage, size: usize, device: &Device) -> Result<Tensor> {
    let side = u32::try_from(size).map_err(|_| candle_core::Error::Msg(format!("image size {size} too large")))?;
    let squashed = if image.dimensions() == (side, side) {
        image.clone()
    } else {
        resize(image, side, side, FilterType::CatmullRom)
    };
    let n = size * size;
    let mut planar = vec![0f32; 3 * n];
    for (i, p) in squashed.pixels().enumerate() {
        for c in 0..3 {
            planar[c * n + i] = f32::from(p[c]) / 127.5 - 1.0;
        }
    }
    Tensor::from_vec(planar, (3, size, size), device)
}
