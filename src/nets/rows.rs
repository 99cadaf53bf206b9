//! The harness keeps observations and actions as flat f64 rows; networks
//! take f32 tensors of shape `[rows, cols]`.

use candle_core::{CpuStorage, Layout, Result, Tensor};

use super::DEVICE;

pub fn rows_to_tensor(rows: &[f64], cols: usize) -> Result<Tensor> {
    let n = if cols == 0 { 0 } else { rows.len() / cols };
    Tensor::from_vec(rows.iter().map(|&x| x as f32).collect::<Vec<f32>>(), (n, cols), &DEVICE)
}

/// A custom op's f32 input, which the op needs contiguous; `what` names
/// the op and the input in the error.
pub(crate) fn f32_slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let (start, end) = l.contiguous_offsets().ok_or_else(|| candle_core::Error::Msg(format!("{what}: non-contiguous input")))?;
    Ok(&s.as_slice::<f32>()?[start..end])
}

/// A tensor's values as one flat f64 row-major vector.
pub fn tensor_to_rows(t: &Tensor) -> Result<Vec<f64>> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?.into_iter().map(f64::from).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_through_a_tensor() {
        let rows = [1.0, -2.5, 3.25, 0.0, 7.0, -1.0];
        let t = rows_to_tensor(&rows, 3).unwrap();
        assert_eq!(t.dims(), &[2, 3]);
        assert_eq!(tensor_to_rows(&t).unwrap(), rows.to_vec());
    }
}
