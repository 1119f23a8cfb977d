//! Sensor models: what a sensor reports of a true value. Noise first
//! (Gaussian, uniform, or the paper's Eq. 12), then bias, then quantisation.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::scene::{SensorFile, SensorKind};

/// The reading of `true_value` through `model`, drawing from `rng`.
pub fn read<R: Rng>(model: &SensorFile, true_value: f64, rng: &mut R) -> f64 {
    let noisy = match model.model {
        SensorKind::None => true_value,
        SensorKind::Gaussian => {
            let unit: f64 = StandardNormal.sample(rng);
            true_value + model.sigma * unit
        }
        SensorKind::Uniform => true_value + model.half_width * (2.0 * rng.random::<f64>() - 1.0),
        SensorKind::Eq12 => true_value + model.lambda * 1e-3 * true_value * (rng.random::<f64>() - 0.5),
    };
    let biased = noisy + model.bias;
    if model.resolution > 0.0 {
        (biased / model.resolution).round() * model.resolution
    } else {
        biased
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn model(kind: SensorKind) -> SensorFile {
        SensorFile {
            model: kind,
            sigma: 0.0,
            half_width: 0.0,
            lambda: 0.0,
            resolution: 0.0,
            bias: 0.0,
        }
    }

    #[test]
    fn eq12_leaves_zero_exact_and_is_bounded() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sensor = SensorFile {
            lambda: 0.5,
            ..model(SensorKind::Eq12)
        };
        assert_eq!(read(&sensor, 0.0, &mut rng), 0.0);
        for _ in 0..1000 {
            let value = read(&sensor, 1.5, &mut rng);
            assert!((value - 1.5).abs() <= 0.5e-3 * 1.5 * 0.5);
        }
    }

    #[test]
    fn resolution_and_bias() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sensor = SensorFile {
            resolution: 1e-3,
            bias: 2e-3,
            ..model(SensorKind::None)
        };
        assert!((read(&sensor, 0.10004, &mut rng) - 0.102).abs() < 1e-12);
    }

    #[test]
    fn gaussian_scatter_matches_sigma() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let sensor = SensorFile {
            sigma: 2e-5,
            ..model(SensorKind::Gaussian)
        };
        let n = 20_000;
        let rms = ((0..n)
            .map(|_| read(&sensor, 1.0, &mut rng) - 1.0)
            .map(|e| e * e)
            .sum::<f64>()
            / n as f64)
            .sqrt();
        assert!((rms / 2e-5 - 1.0).abs() < 0.03, "{rms}");
        let mean_sigma = sensor.sigma_of(1.0);
        assert_eq!(mean_sigma, 2e-5);
    }
}
