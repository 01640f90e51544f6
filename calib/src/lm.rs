//! The bundle adjustment's and the hand-eye refinement's common ground with
//! `levenberg_marquardt`: a problem is its parameter vector, its residuals at
//! any parameters, and their Jacobian; [`Lm`] makes that a
//! `LeastSquaresProblem` (the crate's trait, which cannot be implemented for
//! every such problem at once).

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, Owned};

/// A least-squares problem over a parameter vector.
pub(crate) trait Residuals {
    /// The current parameters.
    fn params(&self) -> &DVector<f64>;
    fn params_mut(&mut self) -> &mut DVector<f64>;
    /// The residuals at parameters `x`.
    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64>;
    /// The residuals' Jacobian at the current parameters.
    fn jacobian_at_params(&self) -> DMatrix<f64>;
}

/// `levenberg_marquardt`'s view of a [`Residuals`] problem.
pub(crate) struct Lm<P>(pub P);

impl<P: Residuals> LeastSquaresProblem<f64, Dyn, Dyn> for Lm<P> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.0.params_mut().copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.0.params().clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.0.all_residuals(self.0.params()))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        Some(self.0.jacobian_at_params())
    }
}
