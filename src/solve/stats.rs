//! The χ² distribution's survival function, for judging whether residuals are
//! plausible under their propagated σ.

/// `P(X > chi2)` for `X ~ χ²(dof)`: the regularized upper incomplete gamma
/// `Q(dof/2, chi2/2)`. Returns 1 for `chi2 <= 0`.
pub fn chi2_survival(chi2: f64, dof: usize) -> f64 {
    if chi2 <= 0.0 || dof == 0 {
        return 1.0;
    }
    upper_regularized_gamma(dof as f64 / 2.0, chi2 / 2.0)
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos approximation (g = 7, n = 9), relative error below 1e-13 for x > 0.
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut sum = COEFFICIENTS[0];
    for (i, c) in COEFFICIENTS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

fn upper_regularized_gamma(a: f64, x: f64) -> f64 {
    let prefactor = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        // Series for the lower function P, then Q = 1 − P.
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut n = a;
        for _ in 0..500 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * prefactor).clamp(0.0, 1.0)
    } else {
        // Continued fraction (modified Lentz) for Q.
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..500 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (prefactor * h).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_dof_is_exponential() {
        for x in [0.1, 1.0, 3.0, 10.0, 50.0] {
            let expected = (-x / 2.0f64).exp();
            assert!(
                (chi2_survival(x, 2) - expected).abs() < 1e-12 * expected.max(1e-300) + 1e-15,
                "x = {x}"
            );
        }
    }

    #[test]
    fn tabulated_quantiles() {
        // χ² quantiles at p = 0.05 and 0.001 (standard tables).
        for (x, dof, p) in [
            (3.841_459, 1, 0.05),
            (9.487_729, 4, 0.05),
            (18.307_04, 10, 0.05),
            (20.515_06, 5, 0.001),
        ] {
            assert!(
                (chi2_survival(x, dof) - p).abs() < 1e-6,
                "dof {dof}: {}",
                chi2_survival(x, dof)
            );
        }
    }
}
