//! Showing the image tower one hypothesis at a time (the paper's section "Hypothesis
//! Ranking" highlights each hypothesis's members in the image), for every hypothesis of
//! a frame in one batch. Two ways, after the single-object literature:
//!
//! - [`dim_outside`]: everything outside the members' boxes is dimmed (FGVP-style visual
//!   prompting). Every hypothesis is its own image, so the whole tower runs per
//!   hypothesis; only the preprocessing is shared.
//! - [`pool_bias`]: the image is left alone and the pooling head's probe is biased
//!   towards the members' patches (FALIP-style attention prompting, in the one place a
//!   SigLIP tower has a CLS-like query). The patch embedding and the whole encoder run
//!   once per frame; each hypothesis costs one probe attention and the head's MLP.
//!
//! Boxes are `[x0, y0, x1, y1]` in pixels of the tower's square input (scale a frame's
//! boxes by `size / width` and `size / height`, as the squash does).

use candle_core::{Result, Tensor};

/// How a hypothesis is shown to the image tower (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Highlight {
    /// Everything outside the members' boxes dimmed to `keep` of its intensity.
    Dim {
        /// Intensity kept outside the boxes, in `[0, 1]`.
        keep: f32,
    },
    /// The pooling head's probe biased by `-strength` away from patches outside the boxes.
    PoolBias {
        /// The bias on other patches' attention logits.
        strength: f32,
    },
}

/// A member's box in the tower's input pixels: `[x0, y0, x1, y1]`.
pub type PixelBox = [f32; 4];

/// Whether the pixel centre `(x, y)` lies in any box.
fn inside(boxes: &[PixelBox], x: f32, y: f32) -> bool {
    boxes.iter().any(|b| x >= b[0] && x < b[2] && y >= b[1] && y < b[3])
}

/// One image per hypothesis, `(H, 3, S, S)`: `pixels (3, S, S)` (values in `[-1, 1]`)
/// with every pixel outside the hypothesis's boxes dimmed to `keep` of its intensity
/// (`keep` in `[0, 1]`; 0 blacks it out).
///
/// # Errors
/// Candle's, for pixels that are not `(3, S, S)`.
pub fn dim_outside(pixels: &Tensor, hypotheses: &[Vec<PixelBox>], keep: f32) -> Result<Tensor> {
    let (c, h, w) = pixels.dims3()?;
    let mut masks = Vec::with_capacity(hypotheses.len() * h * w);
    for boxes in hypotheses {
        for y in 0..h {
            for x in 0..w {
                masks.push(if inside(boxes, x as f32 + 0.5, y as f32 + 0.5) { 1f32 } else { keep });
            }
        }
    }
    let mask = Tensor::from_vec(masks, (hypotheses.len(), 1, h, w), pixels.device())?;
    // Intensity i = (x + 1) / 2 is what dims: (x + 1) * mask - 1.
    let shifted = (pixels + 1.0)?.unsqueeze(0)?.broadcast_as((hypotheses.len(), c, h, w))?;
    (shifted.broadcast_mul(&mask)? - 1.0)?.contiguous()
}

/// The pooling head's bias per hypothesis, `(H, 1, 1, N)` for the `side x side` patch
/// grid of `patch`-pixel patches: 0 on patches a hypothesis's boxes overlap, `-strength`
/// elsewhere (a hypothesis without boxes is left unbiased).
///
/// # Errors
/// Candle's.
pub fn pool_bias(
    hypotheses: &[Vec<PixelBox>],
    side: usize,
    patch: usize,
    strength: f32,
    device: &candle_core::Device,
) -> Result<Tensor> {
    let n = side * side;
    let mut bias = Vec::with_capacity(hypotheses.len() * n);
    let p = patch as f32;
    for boxes in hypotheses {
        for row in 0..side {
            for col in 0..side {
                let (x0, y0) = (col as f32 * p, row as f32 * p);
                let overlaps = boxes.iter().any(|b| b[0] < x0 + p && b[2] > x0 && b[1] < y0 + p && b[3] > y0);
                bias.push(if overlaps || boxes.is_empty() { 0.0 } else { -strength });
            }
        }
    }
    Tensor::from_vec(bias, (hypotheses.len(), 1, 1, n), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimming_keeps_the_boxes_and_darkens_the_rest() {
        let device = candle_core::Device::Cpu;
        let pixels = Tensor::full(0.5f32, (3, 4, 4), &device).unwrap();
        let out = dim_outside(&pixels, &[vec![[0.0, 0.0, 2.0, 2.0]], vec![]], 0.0).unwrap();
        assert_eq!(out.dims(), &[2, 3, 4, 4]);
        let flat: Vec<f32> = out.flatten_all().unwrap().to_vec1().unwrap();
        assert!((flat[0] - 0.5).abs() < 1e-6, "inside the box: unchanged");
        assert!((flat[3] + 1.0).abs() < 1e-6, "outside: black");
        assert!(flat[48..].iter().all(|&x| (x + 1.0).abs() < 1e-6), "no boxes: all dimmed");
    }

    #[test]
    fn the_bias_opens_only_the_members_patches() {
        let device = candle_core::Device::Cpu;
        let b = pool_bias(&[vec![[9.0, 0.0, 15.0, 7.0]], vec![]], 2, 8, 5.0, &device).unwrap();
        let v: Vec<f32> = b.flatten_all().unwrap().to_vec1().unwrap();
        assert_eq!(v, vec![-5.0, 0.0, -5.0, -5.0, 0.0, 0.0, 0.0, 0.0]);
    }
}
