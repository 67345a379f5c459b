//! Layers both networks use, written only with ops that have a backward in candle 0.11.

use candle_core::{D, Result, Tensor};
use candle_nn::{Init, VarBuilder};

/// The layer norm epsilon (PyTorch's default).
pub const LAYER_NORM_EPS: f64 = 1e-5;

/// Layer norm over the last dimension, with learned scale and shift. candle's fused
/// `LayerNorm` has no backward in 0.11, so it is written out here.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    /// `weight` (initialised to 1) and `bias` (0) of width `dim` under `vb`.
    ///
    /// # Errors
    /// candle's, for a stored tensor of another shape.
    pub fn new(dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            weight: vb.get_with_hints(dim, "weight", Init::Const(1.0))?,
            bias: vb.get_with_hints(dim, "bias", Init::Const(0.0))?,
        })
    }

    /// Normalises `x (..., dim)`.
    ///
    /// # Errors
    /// candle's, for a last dimension other than `dim`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mean = x.mean_keepdim(D::Minus1)?;
        let centred = x.broadcast_sub(&mean)?;
        let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
        centred.broadcast_div(&(var + LAYER_NORM_EPS)?.sqrt()?)?.broadcast_mul(&self.weight)?.broadcast_add(&self.bias)
    }
}

/// Feature-wise linear modulation: splits `params` along `dim` into `(delta_gamma,
/// beta)`, each `width` wide, and returns `x (1 + delta_gamma) + beta`, broadcast. The
/// `1 +` makes a zero-initialised modulation the identity.
///
/// # Errors
/// candle's, when `params` is not `2 width` wide along `dim` or does not broadcast.
pub fn film(x: &Tensor, params: &Tensor, dim: usize, width: usize) -> Result<Tensor> {
    let (delta_gamma, beta) = (params.narrow(dim, 0, width)?, params.narrow(dim, width, width)?);
    x.broadcast_mul(&(delta_gamma + 1.0)?)?.broadcast_add(&beta)
}

/// The mean of `x (B, N, d)` over the tokens where `mask (B, N)` is 1: `(B, d)`. Rows with
/// no token give zeros rather than NaN.
///
/// # Errors
/// candle's, for mismatched shapes.
pub fn masked_mean(x: &Tensor, mask: &Tensor) -> Result<Tensor> {
    // A batched product rather than a multiply and a sum over the middle axis: candle
    // reduces a middle axis element by element, and this pool ran over every hypothesis.
    let sum = mask.unsqueeze(1)?.matmul(&x.contiguous()?)?.squeeze(1)?;
    let count = (mask.sum_keepdim(1)? + 1e-6)?;
    sum.broadcast_div(&count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};

    #[test]
    fn layer_norm_matches_the_fused_one_and_has_a_gradient() {
        let dev = Device::Cpu;
        let varmap = candle_nn::VarMap::new();
        let norm = LayerNorm::new(5, VarBuilder::from_varmap(&varmap, DType::F32, &dev)).expect("norm");
        let x = Tensor::new(&[[0.5f32, -1.0, 2.0, 3.0, 0.0], [1.0, 1.0, 1.0, 2.0, -4.0]], &dev).expect("x");
        let ours = norm.forward(&x).expect("forward");
        let fused = candle_nn::ops::layer_norm(
            &x,
            &Tensor::ones(5, DType::F32, &dev).expect("ones"),
            &Tensor::zeros(5, DType::F32, &dev).expect("zeros"),
            LAYER_NORM_EPS as f32,
        )
        .expect("fused");
        let diff = (ours.clone() - fused).and_then(|d| d.abs()).and_then(|d| d.max_all()).expect("diff");
        assert!(diff.to_scalar::<f32>().expect("scalar") < 1e-5);
        let grads = (ours * &x).and_then(|y| y.sum_all()).and_then(|y| y.backward()).expect("backward");
        for var in varmap.all_vars() {
            assert!(grads.get(var.as_tensor()).is_some(), "a variable without a gradient");
        }
    }

    #[test]
    fn film_and_masked_mean() {
        let dev = Device::Cpu;
        let x = Tensor::new(&[[[1f32, 2.0], [3.0, 4.0], [100.0, 100.0]]], &dev).expect("x");
        let mask = Tensor::new(&[[1f32, 1.0, 0.0]], &dev).expect("mask");
        let m = masked_mean(&x, &mask).expect("mean").to_vec2::<f32>().expect("vec");
        assert!((m[0][0] - 2.0).abs() < 1e-4 && (m[0][1] - 3.0).abs() < 1e-4, "{m:?}");
        let empty = masked_mean(&x, &mask.zeros_like().expect("zeros")).expect("mean");
        assert!(empty.to_vec2::<f32>().expect("vec")[0].iter().all(|v| *v == 0.0));
        let params = Tensor::new(&[[1f32, 0.0, 0.5, -1.0]], &dev).expect("params");
        let y = film(&Tensor::new(&[[2f32, 3.0]], &dev).expect("x"), &params, 1, 2).expect("film");
        assert_eq!(y.to_vec2::<f32>().expect("vec"), vec![vec![4.5, 2.0]]);
    }
}
