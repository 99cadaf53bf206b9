//! acme's `LayerNormMLP`: a dense layer, layer norm and tanh, then dense
//! layers with ELU (the last one activated too, heads sit on top).

use candle_core::{Module, Result, Tensor};
use candle_nn::{LayerNorm, Linear};
use rand_chacha::ChaCha8Rng;

use super::activations::{bias_elu, elu, tanh};
use super::dense::dense;
use super::layer_norm::layer_norm;
use super::ParamSet;

#[derive(Clone)]
pub struct Mlp {
    first: Linear,
    norm: LayerNorm,
    rest: Vec<Linear>,
    out: usize,
}

impl Mlp {
    /// `hidden` must hold at least one width.
    pub fn new(params: &mut ParamSet, name: &str, inputs: usize, hidden: &[usize], rng: &mut ChaCha8Rng) -> Result<Self> {
        let (&h0, more) = hidden.split_first().ok_or_else(|| candle_core::Error::Msg(format!("{name}: no hidden layer sizes")))?;
        let first = params.linear(&format!("{name}.0"), inputs, h0, rng)?;
        let norm = params.layer_norm(&format!("{name}.0.norm"), h0)?;
        let mut rest = vec![];
        let mut width = h0;
        for (i, &h) in more.iter().enumerate() {
            rest.push(params.linear(&format!("{name}.{}", i + 1), width, h, rng)?);
            width = h;
        }
        Ok(Self { first, norm, rest, out: width })
    }

    pub fn out_len(&self) -> usize {
        self.out
    }
}

impl Module for Mlp {
    fn forward(&self, xs: &Tensor) -> Result<Tensor> {
        let first = dense(&self.first, xs)?;
        let bias = self.norm.bias().ok_or_else(|| candle_core::Error::Msg("layer norm without a shift".into()))?;
        let mut h = tanh(&layer_norm(&first, self.norm.weight(), bias, self.norm.eps() as f32)?)?;
        for layer in &self.rest {
            h = match layer.bias() {
                // Linear::forward's product, then its bias and the ELU in one pass.
                Some(bias) if h.rank() == 2 => bias_elu(&h.matmul(&layer.weight().t()?)?, bias)?,
                _ => elu(&dense(layer, &h)?)?,
            };
        }
        Ok(h)
    }
}
