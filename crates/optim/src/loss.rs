/// Robust loss on the reprojection error norm, with a scale in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobustLoss {
    /// Plain least squares.
    Squared,
    /// Quadratic below the scale, linear above.
    Huber(f64),
    /// `s² log(1 + r² / s²)`.
    Cauchy(f64),
}

impl RobustLoss {
    /// `(ρ(s), ρ'(s))` for a squared residual norm `s`: the cost and the IRLS weight.
    pub fn evaluate(&self, s: f64) -> (f64, f64) {
        match *self {
            RobustLoss::Squared => (s, 1.0),
            RobustLoss::Huber(k) => {
                if s <= k * k {
                    (s, 1.0)
                } else {
                    let r = s.sqrt();
                    (2.0 * k * r - k * k, k / r)
                }
            }
            RobustLoss::Cauchy(c) => {
                let c2 = c * c;
                (c2 * (s / c2).ln_1p(), 1.0 / (1.0 + s / c2))
            }
        }
    }

    pub(crate) fn is_valid(&self) -> bool {
        match *self {
            RobustLoss::Squared => true,
            RobustLoss::Huber(k) | RobustLoss::Cauchy(k) => k.is_finite() && k > 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_the_derivatives_of_the_costs() {
        for loss in [
            RobustLoss::Squared,
            RobustLoss::Huber(1.5),
            RobustLoss::Cauchy(2.0),
        ] {
            for s in [0.1, 1.0, 4.0, 30.0] {
                let h = 1e-6;
                let d = (loss.evaluate(s + h).0 - loss.evaluate(s - h).0) / (2.0 * h);
                assert!((d - loss.evaluate(s).1).abs() < 1e-6, "{loss:?} at {s}");
            }
        }
    }
}
