//! `basecal solve`: a readings file solved for the base transforms, printed
//! as text, `basecal/solution@1` JSON, URDF, ROS 2 commands or UR kinematics.

use crate::error::Result;
use crate::problem::Problem;
use crate::readings::Readings;
use crate::report;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, Solution, SolveOptions, solve_calibrated};

/// What `basecal solve` found: the solution and the readings it solved (its
/// JSON is `basecal/solution@1`).
#[derive(Debug)]
pub struct SolveOutcome {
    /// The solution.
    pub solution: Solution,
    /// The readings solved (their robots' frames and URDFs, for the URDF,
    /// ROS 2 and UR outputs).
    pub readings: Readings,
}

impl serde::Serialize for SolveOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        report::solution_file(&self.solution).serialize(serializer)
    }
}

impl crate::commands::Report for SolveOutcome {
    const COMMAND: &'static str = "solve";

    fn text(&self) -> String {
        report::to_text(&self.solution)
    }
}

impl SolveOutcome {
    /// A URDF fixed `<joint>` per transform ([`report::to_urdf`]).
    pub fn urdf(&self) -> String {
        report::to_urdf(&self.solution, &self.readings)
    }

    /// ROS 2 `static_transform_publisher` commands ([`report::to_ros2`]).
    pub fn ros2(&self) -> String {
        report::to_ros2(&self.solution, &self.readings)
    }

    /// With `--calibrate`: the UR arm's corrected kinematics
    /// ([`report::to_ur_calibration`]); the error says why not.
    pub fn ur_calibration(&self) -> std::result::Result<String, Problem> {
        report::to_ur_calibration(&self.solution, &self.readings)
    }
}

/// `basecal solve`: solves `readings` with `method` (`ml` also fitting the
/// robots' kinematics with `calibration`).
pub fn solve(
    readings: Readings,
    method: Method,
    options: &SolveOptions,
    calibration: Option<Calibration>,
) -> Result<SolveOutcome> {
    let solution = solve_calibrated(&readings, method, options, calibration)?;
    Ok(SolveOutcome { solution, readings })
}
