//! Least-squares fits of measured series.

/// Least-squares slope of `ln y` against `ln x` (the exponent `k` of `y ~ x^k`), over
/// the points with `x > 0` and `y > 0`; `None` with fewer than two such points or when
/// all their `x` are equal.
pub fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let k = loglog_slope(&[(3.0, 2.0 * 9.0), (10.0, 200.0), (30.0, 1800.0)]).unwrap();
        assert!((k - 2.0).abs() < 1e-12);
        assert_eq!(loglog_slope(&[(3.0, 1.0)]), None);
        assert_eq!(loglog_slope(&[(3.0, 1.0), (3.0, 2.0)]), None);
    }
}
