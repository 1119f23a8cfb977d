//! The one Gauss-Newton minimiser of the solvers: `ml`'s pose fit and
//! `ml --calibrate`'s pose-and-kinematics fit ([`super::ml`],
//! [`super::kinematics`]) are each a [`LeastSquares`] problem.
//!
//! Each iteration solves the normal equations `H·δ = −g` (`H = Σ JᵀWJ`,
//! `g = Σ JᵀWr`), then backtracks: the step is halved until χ² does not
//! rise. It ends when no step lowers χ² (the optimum to machine precision),
//! when the accepted step is shorter than [`Tolerances::step`] or when χ²
//! falls by less than [`Tolerances::chi2`] relative to `1 + χ²`. The
//! inverse of `H` at the optimum is the parameters' covariance.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{Error, Result};

/// Iterations before a fit that has not converged is an error.
pub const MAX_ITERATIONS: usize = 50;
/// Halvings of a step before no step is taken to lower χ².
const MAX_HALVINGS: usize = 20;
/// A candidate is accepted when its χ² is at most the current one times
/// `1 + ACCEPT_RELATIVE` (plus [`ACCEPT_ABSOLUTE`]): rounding may leave it equal.
const ACCEPT_RELATIVE: f64 = 1e-12;
/// The absolute slack of the acceptance test (so that χ² = 0 accepts χ² = 0).
const ACCEPT_ABSOLUTE: f64 = 1e-300;

/// When the iteration ends; a problem may tighten them ([`Tolerances::tightened`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// An accepted step shorter than this (parameters' units mixed: m, rad) ends the iteration.
    pub step: f64,
    /// A χ² improvement below this times `1 + χ²` ends the iteration.
    pub chi2: f64,
}

impl Tolerances {
    /// The tolerances every problem starts from: a picometre / picoradian
    /// step, a relative χ² improvement of 1e-10 (`ml`'s pose fit).
    pub const DEFAULT: Tolerances = Tolerances {
        step: 1e-12,
        chi2: 1e-10,
    };

    /// These tolerances made no looser than `step` and `chi2`.
    pub const fn tightened(self, step: f64, chi2: f64) -> Tolerances {
        Tolerances {
            step: if step < self.step { step } else { self.step },
            chi2: if chi2 < self.chi2 { chi2 } else { self.chi2 },
        }
    }
}

/// How the normal equations are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalSolve {
    /// Cholesky of `H` as it is (parameters of like scale: a pose).
    Cholesky,
    /// Cholesky of the Jacobi-scaled `D·H·D` (`D = diag(H)^-½`), so that
    /// parameters of unlike scale (metres, radians, joint offsets) do not
    /// meet in one pivot; the step is `−H⁻¹·g` through that inverse.
    JacobiScaled,
}

/// The Gauss-Newton normal equations `Jᵀ·W·J`, `Jᵀ·W·r` and `rᵀ·W·r`
/// summed over contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct Normal {
    /// `Σ JᵀWJ`, n×n.
    pub hessian: DMatrix<f64>,
    /// `Σ JᵀWr`, n.
    pub gradient: DVector<f64>,
    /// `Σ rᵀWr`.
    pub chi2: f64,
}

impl Normal {
    /// Zero equations of `n` parameters.
    pub fn zeros(n: usize) -> Normal {
        Normal {
            hessian: DMatrix::zeros(n, n),
            gradient: DVector::zeros(n),
            chi2: 0.0,
        }
    }

    /// Adds one contact: its 3×n residual Jacobian, weight and residual.
    pub fn add(&mut self, jacobian: &DMatrix<f64>, weight: &Matrix3<f64>, residual: &Vector3<f64>) {
        let w = DMatrix::from_column_slice(3, 3, weight.as_slice());
        let r = DVector::from_column_slice(residual.as_slice());
        let jt_w = jacobian.transpose() * &w;
        self.hessian += &jt_w * jacobian;
        self.gradient += &jt_w * &r;
        self.chi2 += (r.transpose() * &w * &r)[(0, 0)];
    }

    /// The Gauss-Newton step `−H⁻¹·g` (`None`: `H` is not positive definite).
    pub fn step(&self, solve: NormalSolve) -> Option<DVector<f64>> {
        match solve {
            NormalSolve::Cholesky => Some(self.hessian.clone().cholesky()?.solve(&(-&self.gradient))),
            NormalSolve::JacobiScaled => Some(self.jacobi_scaled_inverse()? * -&self.gradient),
        }
    }

    /// `H⁻¹`, the parameters' covariance at the optimum (`None`: `H` is not positive definite).
    pub fn inverse(&self, solve: NormalSolve) -> Option<DMatrix<f64>> {
        match solve {
            NormalSolve::Cholesky => Some(self.hessian.clone().cholesky()?.inverse()),
            NormalSolve::JacobiScaled => self.jacobi_scaled_inverse(),
        }
    }

    fn jacobi_scaled_inverse(&self) -> Option<DMatrix<f64>> {
        let scale = DVector::from_iterator(
            self.hessian.nrows(),
            self.hessian
                .diagonal()
                .iter()
                .map(|d| if *d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }),
        );
        let d = DMatrix::from_diagonal(&scale);
        let scaled = &d * &self.hessian * &d;
        let inverse = scaled.cholesky()?.inverse();
        Some(&d * inverse * &d)
    }
}

/// Why a minimisation failed, for the problem to put in its own words
/// ([`LeastSquares::failure`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Failure {
    /// The normal matrix is not positive definite: the contacts do not fix the parameters.
    Singular,
    /// [`MAX_ITERATIONS`] passed, or χ² is not finite.
    NotConverged {
        /// χ² where the iteration stopped.
        chi2: f64,
    },
}

/// A weighted least-squares problem Gauss-Newton can minimise.
pub trait LeastSquares {
    /// The point the iteration moves (a pose; a pose and a kinematic correction).
    type State;

    /// The normal equations at `state`.
    fn normal_equations(&self, state: &Self::State) -> Result<Normal>;

    /// `state` moved by `step` (one entry per column of the normal equations).
    fn moved(&self, state: &Self::State, step: &DVector<f64>) -> Result<Self::State>;

    /// The error a failure is reported as.
    fn failure(&self, failure: Failure) -> Error;
}

/// How a problem is minimised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// When the iteration ends.
    pub tolerances: Tolerances,
    /// How the normal equations are solved (steps and covariance alike).
    pub solve: NormalSolve,
}

/// The optimum of a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum<S> {
    /// The state at the optimum.
    pub state: S,
    /// The normal equations there.
    pub normal: Normal,
    /// The parameters' covariance, the inverse of the normal matrix.
    pub covariance: DMatrix<f64>,
}

/// Minimises `problem` from `start` by Gauss-Newton with backtracking.
pub fn minimise<P: LeastSquares>(problem: &P, start: P::State, settings: &Settings) -> Result<Minimum<P::State>> {
    let mut state = start;
    let mut normal = problem.normal_equations(&state)?;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let step = normal
            .step(settings.solve)
            .ok_or_else(|| problem.failure(Failure::Singular))?;
        // Backtrack if a full step raises χ² (it should not near the optimum).
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let candidate = problem.moved(&state, &(&step * scale))?;
            let candidate_normal = problem.normal_equations(&candidate)?;
            if candidate_normal.chi2 <= normal.chi2 * (1.0 + ACCEPT_RELATIVE) + ACCEPT_ABSOLUTE {
                accepted = Some((candidate, candidate_normal));
                break;
            }
            scale *= 0.5;
        }
        let Some((candidate, candidate_normal)) = accepted else {
            // No step lowers χ²: the optimum to machine precision.
            converged = true;
            break;
        };
        let improvement = normal.chi2 - candidate_normal.chi2;
        state = candidate;
        normal = candidate_normal;
        if step.norm() * scale < settings.tolerances.step
            || improvement <= settings.tolerances.chi2 * (1.0 + normal.chi2)
        {
            converged = true;
            break;
        }
    }
    if !converged || !normal.chi2.is_finite() {
        return Err(problem.failure(Failure::NotConverged { chi2: normal.chi2 }));
    }
    let covariance = normal
        .inverse(settings.solve)
        .ok_or_else(|| problem.failure(Failure::Singular))?;
    Ok(Minimum {
        state,
        normal,
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fits `y = a·x + b·x²` to three points: linear in (a, b), so one step reaches the optimum.
    struct Quadratic {
        points: Vec<(f64, f64)>,
    }

    impl LeastSquares for Quadratic {
        type State = [f64; 2];

        fn normal_equations(&self, state: &[f64; 2]) -> Result<Normal> {
            let mut normal = Normal::zeros(2);
            for &(x, y) in &self.points {
                let jacobian = DMatrix::from_row_slice(3, 2, &[x, x * x, 0.0, 0.0, 0.0, 0.0]);
                let residual = Vector3::new(state[0] * x + state[1] * x * x - y, 0.0, 0.0);
                normal.add(&jacobian, &Matrix3::identity(), &residual);
            }
            Ok(normal)
        }

        fn moved(&self, state: &[f64; 2], step: &DVector<f64>) -> Result<[f64; 2]> {
            Ok([state[0] + step[0], state[1] + step[1]])
        }

        fn failure(&self, failure: Failure) -> Error {
            Error::Degenerate {
                robot: "test".to_string(),
                message: format!("{failure:?}"),
            }
        }
    }

    #[test]
    fn tightened_never_loosens() {
        let tight = Tolerances::DEFAULT.tightened(1e-13, 1e-14);
        assert_eq!((tight.step, tight.chi2), (1e-13, 1e-14));
        assert_eq!(Tolerances::DEFAULT.tightened(1.0, 1.0), Tolerances::DEFAULT);
    }

    #[test]
    fn both_solves_reach_the_linear_optimum() {
        let problem = Quadratic {
            points: vec![(1.0, 3.0), (2.0, 10.0), (3.0, 21.0)],
        };
        for solve in [NormalSolve::Cholesky, NormalSolve::JacobiScaled] {
            let settings = Settings {
                tolerances: Tolerances::DEFAULT,
                solve,
            };
            let minimum = minimise(&problem, [0.0, 0.0], &settings).unwrap();
            let [a, b] = minimum.state;
            assert!((a - 1.0).abs() < 1e-9 && (b - 2.0).abs() < 1e-9, "{solve:?}: {a}, {b}");
            assert!(minimum.normal.chi2 < 1e-18, "{solve:?}: {}", minimum.normal.chi2);
            assert_eq!(minimum.covariance.shape(), (2, 2));
        }
    }

    #[test]
    fn a_singular_problem_is_the_problems_error() {
        let problem = Quadratic {
            points: vec![(0.0, 1.0)],
        };
        let settings = Settings {
            tolerances: Tolerances::DEFAULT,
            solve: NormalSolve::Cholesky,
        };
        let error = minimise(&problem, [0.0, 0.0], &settings).unwrap_err();
        assert!(error.to_string().contains("Singular"), "{error}");
    }
}
