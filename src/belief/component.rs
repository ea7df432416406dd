//! One Gaussian component of the homotopic mixture (paper eq. 3): its class, its weight
//! `w_{c|h}` within the class, its mean `mu_c` and covariance `Sigma_c` over the interleaved
//! trajectory vector, and the checked reading of the covariance from a model file.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// One Gaussian component of the homotopic mixture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Index of its class in [`HomotopicModel::classes`](super::HomotopicModel::classes).
    pub class: usize,
    /// Weight within its class (the weights of a class sum to 1).
    pub weight_in_class: f64,
    /// Mean, length `2T`, interleaved `x, y` per time.
    pub mean: DVector<f64>,
    /// Covariance, `2T x 2T`, symmetric positive definite (ridge included).
    #[serde(deserialize_with = "checked_matrix")]
    pub cov: DMatrix<f64>,
}

/// Read a matrix stored in nalgebra's serde layout `(data, nrows, ncols)`, refusing sizes whose
/// product overflows or differs from the data length (nalgebra's own reader multiplies
/// unchecked, which a damaged model file could overflow).
fn checked_matrix<'de, D: serde::Deserializer<'de>>(de: D) -> Result<DMatrix<f64>, D::Error> {
    let (data, nrows, ncols): (Vec<f64>, usize, usize) = Deserialize::deserialize(de)?;
    match nrows.checked_mul(ncols) {
        Some(n) if n == data.len() => Ok(DMatrix::from_vec(nrows, ncols, data)),
        _ => Err(serde::de::Error::custom(format!(
            "a {nrows} x {ncols} matrix with {} entries",
            data.len()
        ))),
    }
}
