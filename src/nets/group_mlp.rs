//! Several MLPs that read the same input, run as one network: the first
//! layers of all groups are one matmul (they share their input), each group's
//! layer norm and later layers are batched matmuls over the group axis, and
//! each group's output head is padded to the widest group. The learned
//! dynamics model's one-MLP-per-observation-group (App. C) in a few large
//! matmuls instead of many small ones.

use candle_core::{Result, Tensor};
use candle_nn::Linear;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::activations::bias_elu;
use super::dense::{bias_add, dense};
use super::group_norm::group_norm_tanh;
use super::ParamSet;

#[derive(Clone)]
pub struct GroupMlp {
    first: Linear,
    /// Per-group layer-norm scale and shift, `[groups, width]`.
    norm_scale: Tensor,
    norm_shift: Tensor,
    /// Later layers: weights `[groups, in, out]`, biases `[groups, 1, out]`.
    layers: Vec<(Tensor, Tensor)>,
    outputs: Vec<usize>,
    groups: usize,
    width: usize,
}

/// `values` uniform in ±`bound`.
fn uniform(rng: &mut ChaCha8Rng, n: usize, bound: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
}

impl GroupMlp {
    /// One MLP per entry of `outputs` (its output width), each `inputs →
    /// hidden[0] → … → outputs[g]`; the head's weights start at `head_scale`
    /// times PyTorch's default and its biases at zero.
    pub fn new(params: &mut ParamSet, name: &str, inputs: usize, hidden: &[usize], outputs: &[usize], head_scale: f32, rng: &mut ChaCha8Rng) -> Result<Self> {
        let (&h0, more) = hidden.split_first().ok_or_else(|| candle_core::Error::Msg(format!("{name}: no hidden layer sizes")))?;
        let groups = outputs.len();
        let first = params.linear(&format!("{name}.0"), inputs, groups * h0, rng)?;
        let norm_scale = params.add(format!("{name}.0.norm.weight"), vec![1.0; groups * h0], &[groups, h0])?;
        let norm_shift = params.add(format!("{name}.0.norm.bias"), vec![0.0; groups * h0], &[groups, h0])?;
        let mut layers = vec![];
        let mut width = h0;
        let widest = outputs.iter().copied().max().unwrap_or(0);
        for (i, &h) in more.iter().chain(std::iter::once(&widest)).enumerate() {
            let is_head = i == more.len();
            let bound = if is_head { head_scale } else { 1.0 } / (width as f32).sqrt();
            let w = params.add(format!("{name}.{}.weight", i + 1), uniform(rng, groups * width * h, bound), &[groups, width, h])?;
            let b = if is_head { vec![0.0; groups * h] } else { uniform(rng, groups * h, bound) };
            let b = params.add(format!("{name}.{}.bias", i + 1), b, &[groups, 1, h])?;
            layers.push((w, b));
            width = h;
        }
        Ok(Self { first, norm_scale, norm_shift, layers, outputs: outputs.to_vec(), groups, width: h0 })
    }

    pub fn groups(&self) -> usize {
        self.groups
    }

    /// Each group's output `[rows, outputs[g]]`, in group order.
    pub fn forward_groups(&self, xs: &Tensor) -> Result<Vec<Tensor>> {
        let rows = xs.dim(0)?;
        // [rows, groups * width] -> [rows, groups, width], normalised per group.
        let h = dense(&self.first, xs)?.reshape((rows, self.groups, self.width))?;
        // [groups, rows, width] for the batched matmuls over groups.
        let mut h = group_norm_tanh(&h, &self.norm_scale, &self.norm_shift)?;
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let product = h.matmul(w)?;
            h = if i < last { bias_elu(&product, b)? } else { bias_add(&product, b)? };
        }
        (0..self.groups).map(|g| h.get(g)?.narrow(1, 0, self.outputs[g])).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::DEVICE;
    use candle_core::Module;
    use rand::SeedableRng;

    /// Group g of the fused network equals an MLP built from group g's slices alone.
    #[test]
    fn each_group_is_its_own_mlp() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut params = ParamSet::new();
        let net = GroupMlp::new(&mut params, "g", 5, &[4, 3], &[2, 1], 1.0, &mut rng).unwrap();
        let x = Tensor::from_vec(uniform(&mut rng, 15, 2.0), (3, 5), &DEVICE).unwrap();
        let outs = net.forward_groups(&x).unwrap();
        assert_eq!(outs[0].dims(), &[3, 2]);
        assert_eq!(outs[1].dims(), &[3, 1]);
        for g in 0..2 {
            let w0 = net.first.weight().narrow(0, g * 4, 4).unwrap();
            let b0 = net.first.bias().unwrap().narrow(0, g * 4, 4).unwrap();
            let h = x.matmul(&w0.t().unwrap()).unwrap().broadcast_add(&b0).unwrap();
            let norm = candle_nn::LayerNorm::new(net.norm_scale.get(g).unwrap(), net.norm_shift.get(g).unwrap(), 1e-5);
            let mut h = norm.forward(&h).unwrap().tanh().unwrap();
            for (i, (w, b)) in net.layers.iter().enumerate() {
                h = h.matmul(&w.get(g).unwrap()).unwrap().broadcast_add(&b.get(g).unwrap()).unwrap();
                if i == 0 {
                    h = h.elu(1.0).unwrap();
                }
            }
            let want = h.narrow(1, 0, [2, 1][g]).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let got = outs[g].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            for (a, b) in want.iter().zip(&got) {
                assert!((a - b).abs() < 1e-5, "group {g}: {want:?} vs {got:?}");
            }
        }
    }
}
