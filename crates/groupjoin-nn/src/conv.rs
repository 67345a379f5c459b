//! The goal decoder's convolutions as one matrix product each (im2col + gemm), with the
//! weights, and so the results, of candle's `Conv2d` and `ConvTranspose2d`.
//!
//! Why: the decoder's layers are small (10 to 64 channels on maps of 6 to 48 cells a
//! side, the paper's "Goal Prediction" Pose Decoder). candle 0.11's CPU convolution
//! gathers each tile of patches element by element and multiplies tiles of a few
//! hundred pixels, and its transposed convolution is a direct loop of dot products;
//! together they were about 70 % of a 20-person prediction. Here the patches are a
//! handful of whole-tensor copies and each layer is one `matmul`, built only from ops
//! with a backward pass, so the same code trains.
//!
//! Covered shapes: a 3 × 3 convolution with padding 1 and stride 1 or 2, and a 4 × 4
//! transposed convolution with stride 2 and padding 1 (which doubles the side). Any
//! other configuration, or an odd side with stride 2, is passed to candle's own layer.

use candle_core::{Result, Tensor};
use candle_nn::{Conv2d, ConvTranspose2d, Module};

/// `x (B, C, H, W)` -> `(B, C * 9, Ho * Wo)`: the 3 × 3 neighbourhoods of the
/// zero-padded input at stride `stride`, ordered (channel, row, column) as a
/// `(Cout, C, 3, 3)` kernel flattens.
fn patches3x3(x: &Tensor, stride: usize) -> Result<Tensor> {
    let (b, c, h, w) = x.dims4()?;
    let (ho, wo) = (h / stride, w / stride);
    let padded = x.pad_with_zeros(2, 1, 1)?.pad_with_zeros(3, 1, 1)?;
    let mut taps = Vec::with_capacity(9);
    for dy in 0..3 {
        let rows = padded.narrow(2, dy, h)?;
        for dx in 0..3 {
            let tap = rows.narrow(3, dx, w)?;
            let tap = if stride == 1 {
                tap
            } else {
                // Every other row and column: the even positions of the (H/2, 2) split.
                tap.contiguous()?.reshape((b, c, ho, 2, wo, 2))?.narrow(3, 0, 1)?.narrow(5, 0, 1)?
            };
            taps.push(tap.reshape((b, c, 1, ho * wo))?);
        }
    }
    Tensor::cat(&taps, 2)?.reshape((b, c * 9, ho * wo))
}

/// `(B, Cout, N) + bias (Cout)`.
fn add_bias(y: Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
    match bias {
        Some(bias) => y.broadcast_add(&bias.reshape((1, (), 1))?),
        None => Ok(y),
    }
}

/// `conv.forward(x)`, as one matrix product where the layer is a 3 × 3 convolution with
/// padding 1, stride 1 or 2, no dilation and one group (the other cases go to candle).
pub fn conv2d(conv: &Conv2d, x: &Tensor) -> Result<Tensor> {
    let cfg = conv.config();
    let (cout, cin, kh, kw) = conv.weight().dims4()?;
    let (b, _, h, w) = x.dims4()?;
    let strided_even = cfg.stride == 1 || (cfg.stride == 2 && h % 2 == 0 && w % 2 == 0);
    if (kh, kw) != (3, 3) || cfg.padding != 1 || cfg.dilation != 1 || cfg.groups != 1 || !strided_even {
        return conv.forward(x);
    }
    let cols = patches3x3(x, cfg.stride)?;
    let y = conv.weight().reshape((cout, cin * 9))?.broadcast_matmul(&cols)?;
    add_bias(y, conv.bias())?.reshape((b, cout, h / cfg.stride, w / cfg.stride))
}

/// `up.forward(x)`, as one matrix product where the layer is a 4 × 4 transposed
/// convolution with stride 2, padding 1, no output padding and no dilation (the other
/// cases go to candle).
///
/// Output cell `(2m + a, 2n + b)` reads the inputs `m - 1 ..= m + 1` (and the same for
/// columns) through kernel row `3 + a - 2 dy` for neighbour `dy`, where that row exists:
/// each of the four phases `(a, b)` is a 3 × 3 convolution of the input padded by one,
/// with some taps zero. All four are one product with a `(4 Cout, Cin 9)` matrix.
pub fn conv_transpose2d(up: &ConvTranspose2d, x: &Tensor) -> Result<Tensor> {
    let cfg = up.config();
    let (cin, cout, kh, kw) = up.weight().dims4()?;
    if (kh, kw) != (4, 4) || cfg.stride != 2 || cfg.padding != 1 || cfg.output_padding != 0 || cfg.dilation != 1 {
        return up.forward(x);
    }
    let (b, _, h, w) = x.dims4()?;
    let device = x.device();
    // Kernel rows and columns padded by a zero on each side, so that the rows 3 + a - 2 dy
    // that do not exist (-1 and 4) read zeros at padded indices 0 and 5.
    let kernel = up.weight().pad_with_zeros(2, 1, 1)?.pad_with_zeros(3, 1, 1)?;
    let taps = |phase: u32| Tensor::new(&[4 + phase, 2 + phase, phase], device);
    let mut phases = Vec::with_capacity(4);
    for a in 0..2 {
        let rows = kernel.index_select(&taps(a)?, 2)?;
        for bb in 0..2 {
            let k = rows.index_select(&taps(bb)?, 3)?; // (Cin, Cout, 3, 3)
            phases.push(k.transpose(0, 1)?.contiguous()?.reshape((cout, cin * 9))?);
        }
    }
    let weight = Tensor::cat(&phases, 0)?; // (4 Cout, Cin 9), phase (a, b) major
    let y = weight.broadcast_matmul(&patches3x3(x, 1)?)?; // (B, 4 Cout, H W)
    let y = y.reshape((b, 2, 2, cout, h, w))?.permute((0, 3, 4, 1, 5, 2))?;
    let y = y.contiguous()?.reshape((b, cout, 2 * h * 2 * w))?;
    add_bias(y, up.bias())?.reshape((b, cout, 2 * h, 2 * w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, DType, Device, Var};
    use candle_nn::{Conv2dConfig, ConvTranspose2dConfig, VarBuilder, VarMap};

    /// Largest absolute difference between two tensors of the same shape.
    fn max_abs_diff(a: &Tensor, b: &Tensor) -> Result<f32> {
        (a - b)?.abs()?.flatten_all()?.max(D::Minus1)?.to_scalar::<f32>()
    }

    fn random(shape: &[usize], seed: u64) -> Tensor {
        // A fixed pseudo-random fill, so that the comparison is reproducible.
        let n: usize = shape.iter().product();
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let v: Vec<f32> = (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((s >> 40) as f32 / (1u64 << 24) as f32) - 0.5
            })
            .collect();
        Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
    }

    #[test]
    fn a_3x3_convolution_matches_candles_at_both_strides() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        for (i, (cin, cout, stride, side)) in
            [(14, 10, 1, 48), (10, 20, 2, 48), (40, 64, 2, 12), (128, 64, 1, 6)].into_iter().enumerate()
        {
            let cfg = Conv2dConfig { padding: 1, stride, ..Default::default() };
            let conv = candle_nn::conv2d(cin, cout, 3, cfg, vb.pp(format!("c{i}"))).unwrap();
            let x = random(&[2, cin, side, side], i as u64);
            let (ours, theirs) = (conv2d(&conv, &x).unwrap(), conv.forward(&x).unwrap());
            assert_eq!(ours.dims(), theirs.dims());
            let diff = max_abs_diff(&ours, &theirs).unwrap();
            assert!(diff < 1e-5, "{cin}->{cout} stride {stride}: {diff}");
        }
    }

    #[test]
    fn a_transposed_convolution_matches_candles_and_doubles_the_side() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        for (i, (cin, cout, side)) in [(64, 40, 6), (20, 10, 24), (3, 2, 5)].into_iter().enumerate() {
            let cfg = ConvTranspose2dConfig { padding: 1, stride: 2, ..Default::default() };
            let up = candle_nn::conv_transpose2d(cin, cout, 4, cfg, vb.pp(format!("u{i}"))).unwrap();
            let x = random(&[2, cin, side, side], 10 + i as u64);
            let (ours, theirs) = (conv_transpose2d(&up, &x).unwrap(), up.forward(&x).unwrap());
            assert_eq!(ours.dims(), &[2, cout, 2 * side, 2 * side]);
            let diff = max_abs_diff(&ours, &theirs).unwrap();
            assert!(diff < 1e-5, "{cin}->{cout} at {side}: {diff}");
        }
    }

    #[test]
    fn other_shapes_fall_back_to_candle() {
        let vb = VarBuilder::from_varmap(&VarMap::new(), DType::F32, &Device::Cpu);
        let cfg = Conv2dConfig { padding: 2, ..Default::default() };
        let conv = candle_nn::conv2d(3, 4, 5, cfg, vb.pp("c")).unwrap();
        let odd = candle_nn::conv2d(3, 4, 3, Conv2dConfig { padding: 1, stride: 2, ..Default::default() }, vb.pp("o"))
            .unwrap();
        let x = random(&[1, 3, 7, 7], 3);
        assert_eq!(max_abs_diff(&conv2d(&conv, &x).unwrap(), &conv.forward(&x).unwrap()).unwrap(), 0.0);
        assert_eq!(max_abs_diff(&conv2d(&odd, &x).unwrap(), &odd.forward(&x).unwrap()).unwrap(), 0.0);
    }

    #[test]
    fn the_gradients_match_candles() {
        // Both layers train through these functions: their gradients are candle's.
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let conv = candle_nn::conv2d(4, 6, 3, Conv2dConfig { padding: 1, stride: 2, ..Default::default() }, vb.pp("c"))
            .unwrap();
        let cfg = ConvTranspose2dConfig { padding: 1, stride: 2, ..Default::default() };
        let up = candle_nn::conv_transpose2d(6, 3, 4, cfg, vb.pp("u")).unwrap();
        let x = Var::from_tensor(&random(&[2, 4, 8, 8], 5)).unwrap();
        let target = random(&[2, 3, 8, 8], 6);
        let loss = |ours: bool| {
            let y = if ours {
                conv_transpose2d(&up, &conv2d(&conv, x.as_tensor()).unwrap()).unwrap()
            } else {
                up.forward(&conv.forward(x.as_tensor()).unwrap()).unwrap()
            };
            (y - &target).unwrap().sqr().unwrap().sum_all().unwrap()
        };
        let (ours, theirs) = (loss(true).backward().unwrap(), loss(false).backward().unwrap());
        let mut checked = 0;
        for var in varmap.all_vars().iter().map(Var::as_tensor).chain([x.as_tensor()]) {
            let (a, b) = (ours.get(var).unwrap(), theirs.get(var).unwrap());
            let scale = b.abs().unwrap().flatten_all().unwrap().max(D::Minus1).unwrap().to_scalar::<f32>().unwrap();
            assert!(max_abs_diff(a, b).unwrap() <= 1e-4 * scale.max(1.0));
            checked += 1;
        }
        assert_eq!(checked, 5, "the two weights, the two biases and the input");
    }
}
