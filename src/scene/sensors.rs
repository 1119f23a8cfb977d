//! The `[sensors]` table: the stand's and the joints' sensor models.

use super::*;

/// A sensor model: `model` is `none`, `gaussian` (`sigma`), `uniform`
/// (`half_width`) or `eq12` (the paper's `u = t + λ·1e-3·t·(U − 0.5)`,
/// `lambda`); then `bias` is added and the value rounded to `resolution`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFile {
    /// `none`, `gaussian`, `uniform` or `eq12`.
    pub model: SensorKind,
    /// 1σ for `gaussian`, in the sensor's unit (rad or m).
    #[serde(default)]
    pub sigma: f64,
    /// Half width for `uniform`, in the sensor's unit.
    #[serde(default)]
    pub half_width: f64,
    /// λ for `eq12`.
    #[serde(default)]
    pub lambda: f64,
    /// Quantisation step, in the sensor's unit (default 0: none).
    #[serde(default)]
    pub resolution: f64,
    /// Constant bias, in the sensor's unit (default 0).
    #[serde(default)]
    pub bias: f64,
}

/// The kind of a sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Exact reading.
    None,
    /// Gaussian noise.
    Gaussian,
    /// Uniform noise.
    Uniform,
    /// The paper's Eq. 12.
    Eq12,
}

impl Default for SensorFile {
    fn default() -> Self {
        SensorFile {
            model: SensorKind::None,
            sigma: 0.0,
            half_width: 0.0,
            lambda: 0.0,
            resolution: 0.0,
            bias: 0.0,
        }
    }
}

impl SensorFile {
    /// The 1σ of the noise that does not scale with the value: Gaussian,
    /// uniform and quantisation (counted as uniform).
    pub fn absolute_sigma(&self) -> f64 {
        self.sigma_of(0.0)
    }

    /// The 1σ per unit of the value of the noise that scales with it (Eq. 12: `λ·1e-3/√12`; else 0).
    pub fn relative_sigma(&self) -> f64 {
        match self.model {
            SensorKind::Eq12 => self.lambda * 1e-3 / 12f64.sqrt(),
            _ => 0.0,
        }
    }

    /// The 1σ this model adds to a reading near `typical_value`, for
    /// weighting the solver (quantisation counted as uniform).
    pub fn sigma_of(&self, typical_value: f64) -> f64 {
        let noise = match self.model {
            SensorKind::None => 0.0,
            SensorKind::Gaussian => self.sigma,
            SensorKind::Uniform => self.half_width / 3f64.sqrt(),
            SensorKind::Eq12 => self.lambda * 1e-3 * typical_value.abs() / 12f64.sqrt(),
        };
        let quantisation = self.resolution / 12f64.sqrt();
        (noise * noise + quantisation * quantisation).sqrt()
    }
}

/// `[sensors]`: one model per kind of sensor (default: exact).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsFile {
    /// Every joint encoder of every robot.
    pub joint: SensorFile,
    /// The laser range finder (`slide_m`).
    pub laser: SensorFile,
    /// The pivot angle sensor (`rod_angle_rad`).
    pub angle: SensorFile,
    /// The rod's displacement sensor (`rod_length_m`).
    pub displacement: SensorFile,
}

/// Smallest non-zero sensor resolution, rad or m.
pub const MIN_RESOLUTION: f64 = 1e-12;

pub(super) fn validate_sensors(at: &Located, sensors: &SensorsFile) -> Result<()> {
    for (name, sensor, bound) in [
        ("joint", &sensors.joint, 0.1),
        ("laser", &sensors.laser, 0.1),
        ("angle", &sensors.angle, 0.1),
        ("displacement", &sensors.displacement, 0.1),
    ] {
        for (field, value) in [
            ("sigma", sensor.sigma),
            ("half_width", sensor.half_width),
            ("resolution", sensor.resolution),
        ] {
            at.within(&format!("sensors.{name}.{field}"), value, 0.0, bound, " (rad or m)")?;
        }
        // A resolution is 0 (none) or a step a reading can be divided by.
        if sensor.resolution != 0.0 && sensor.resolution < MIN_RESOLUTION {
            return Err(at.err(
                format!("sensors.{name}.resolution"),
                format!(
                    "{} is neither 0 (no quantisation) nor at least {}",
                    show_number(sensor.resolution),
                    show_number(MIN_RESOLUTION)
                ),
            ));
        }
        at.within(&format!("sensors.{name}.lambda"), sensor.lambda, 0.0, 100.0, "")?;
        // The readings file states this 1σ (`sensors::solver_sigma`); it
        // must be one a readings file may state.
        let sigma = sensor.sigma_of(1.0);
        if sigma > MAX_SIGMA {
            return Err(at.err(
                format!("sensors.{name}"),
                format!(
                    "its noise and resolution give a 1σ of {}, more than {} (the largest a readings file \
                     states); lower sigma, half_width or resolution",
                    show_number(sigma),
                    show_number(MAX_SIGMA)
                ),
            ));
        }
        at.within(
            &format!("sensors.{name}.bias"),
            sensor.bias,
            -bound,
            bound,
            " (rad or m)",
        )?;
    }
    Ok(())
}
