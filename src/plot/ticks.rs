//! Tick positions ("nice" 1-2-5 steps, or decades on log axes) and labels.

/// One tick on an axis. `pos` is in axis space (log10 of the value on a log
/// axis); minor ticks have no label.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Tick {
    pub pos: f64,
    pub label: Option<String>,
}

/// The 1-2-5 step (times a power of ten) at or above `raw`.
fn nice_step(raw: f64) -> f64 {
    let e = raw.log10().floor();
    let base = 10f64.powf(e);
    let m = raw / base;
    let nm = if m <= 1.0 + 1e-9 {
        1.0
    } else if m <= 2.0 + 1e-9 {
        2.0
    } else if m <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    nm * base
}

/// Tick values at multiples of a 1-2-5 step inside `[lo, hi]`, about `target`
/// of them (never more than `target + 1`). Empty for an empty or non-finite
/// range.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    linear_values(lo, hi, target).0
}

fn linear_values(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if !(lo.is_finite() && hi.is_finite() && span.is_finite() && span > 0.0) {
        return (Vec::new(), 0.0);
    }
    let step = nice_step(span / target.max(1) as f64);
    if !(step.is_finite() && step > 0.0) {
        return (Vec::new(), 0.0);
    }
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    if !(k0.is_finite() && k1.is_finite()) || k1 - k0 > 1000.0 {
        return (Vec::new(), step);
    }
    let mut out = Vec::new();
    let mut k = k0;
    while k <= k1 {
        let v = k * step;
        out.push(if v.abs() < step * 1e-6 { 0.0 } else { v });
        k += 1.0;
    }
    (out, step)
}

/// Labels for linear ticks with step `step`: fixed decimals matching the step,
/// or `1.5e-4` style when the values are very large or very small.
fn linear_labels(values: &[f64], step: f64) -> Vec<String> {
    let e_step = (step.log10() + 1e-9).floor() as i32;
    let max_abs = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let sci = max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3);
    values
        .iter()
        .map(|&v| {
            if v == 0.0 {
                "0".to_string()
            } else if sci {
                let ev = (v.abs().log10() + 1e-9).floor() as i32;
                let d = (ev - e_step).clamp(0, 6) as usize;
                format!("{v:.d$e}")
            } else {
                let d = (-e_step).clamp(0, 12) as usize;
                format!("{v:.d$}")
            }
        })
        .collect()
}

/// Labelled linear ticks, about `target` of them.
pub(crate) fn linear(lo: f64, hi: f64, target: usize) -> Vec<Tick> {
    let (values, step) = linear_values(lo, hi, target);
    let labels = linear_labels(&values, step);
    values
        .into_iter()
        .zip(labels)
        .map(|(pos, l)| Tick {
            pos,
            label: Some(l),
        })
        .collect()
}

/// Ticks for a log10 axis spanning `lo..hi` (in log10 units): labelled
/// decades (`1e-3`), thinned to at most `max_major`, with unlabelled minor
/// ticks at 2..9 times each decade when every decade is shown. Narrow ranges
/// get labelled 2x and 5x ticks (`2e-3`), or all of 1..9x.
pub(crate) fn log(lo: f64, hi: f64, max_major: usize) -> Vec<Tick> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    let max_major = max_major.max(2);
    let e0 = (lo - 1e-9).ceil() as i64;
    let e1 = (hi + 1e-9).floor() as i64;
    let lab = |k: i64, e: i64| Some(format!("{k}e{e}"));
    let in_range = |p: f64| p >= lo - 1e-9 && p <= hi + 1e-9;
    let decades = e1 - e0 + 1;
    let mut out = Vec::new();
    if decades >= 2 {
        let stride = [1, 2, 3, 5, 10, 20, 50, 100, 200, 500]
            .into_iter()
            .find(|&s| (decades + s - 1) / s <= max_major as i64)
            .unwrap_or(1000);
        for e in e0..=e1 {
            if e.rem_euclid(stride) == 0 {
                out.push(Tick {
                    pos: e as f64,
                    label: lab(1, e),
                });
            }
        }
        if stride == 1 && decades <= 40 {
            for e in (e0 - 1)..=e1 {
                for k in 2..=9 {
                    let p = e as f64 + (k as f64).log10();
                    if in_range(p) {
                        out.push(Tick {
                            pos: p,
                            label: None,
                        });
                    }
                }
            }
        }
        return out;
    }
    // Less than two decades inside: label some multiples too.
    for ks in [&[1, 2, 5][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9][..]] {
        out.clear();
        for e in (e0 - 1)..=e1 {
            for &k in ks {
                let p = e as f64 + (k as f64).log10();
                if in_range(p) {
                    out.push(Tick {
                        pos: p,
                        label: lab(k, e),
                    });
                }
            }
        }
        if out.len() >= 2 && out.len() <= max_major.max(3) * 2 {
            return out;
        }
    }
    if out.len() >= 2 {
        return out;
    }
    // Within a fraction of a decade: linear ticks on the values themselves.
    let (values, step) = linear_values(10f64.powf(lo), 10f64.powf(hi), 4);
    let labels = linear_labels(&values, step);
    values
        .into_iter()
        .zip(labels)
        .filter(|(v, _)| *v > 0.0)
        .map(|(v, l)| Tick {
            pos: v.log10(),
            label: Some(l),
        })
        .collect()
}

/// Picks the densest tick set (at most `max_target`) whose labels, placed
/// `extent(label)` pixels long along an axis of `len_px` pixels, keep at
/// least `gap` pixels apart.
pub(crate) fn fit(
    make: impl Fn(usize) -> Vec<Tick>,
    len_px: f64,
    span: f64,
    extent: impl Fn(&str) -> f64,
    gap: f64,
    max_target: usize,
) -> Vec<Tick> {
    let max_target = max_target.max(2);
    let mut last = Vec::new();
    for target in (2..=max_target).rev() {
        let ticks = make(target);
        let labelled: Vec<&Tick> = ticks.iter().filter(|t| t.label.is_some()).collect();
        let ok = labelled.windows(2).all(|w| {
            let d = (w[1].pos - w[0].pos).abs() / span * len_px;
            let need = (extent(w[0].label.as_deref().unwrap_or(""))
                + extent(w[1].label.as_deref().unwrap_or("")))
                / 2.0
                + gap;
            d >= need
        });
        if ok {
            return ticks;
        }
        last = ticks;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_nice() {
        assert_eq!(
            nice_ticks(0.0, 1.0, 5),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = nice_ticks(-0.013, 0.027, 4);
        assert_eq!(t.len(), 4);
        assert!(nice_ticks(1.0, 1.0, 5).is_empty());
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
    }

    #[test]
    fn labels() {
        let l: Vec<_> = linear(0.0, 1.0, 5)
            .into_iter()
            .map(|t| t.label.unwrap())
            .collect();
        assert_eq!(l, ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let l: Vec<_> = linear(0.0, 3e-4, 3)
            .into_iter()
            .map(|t| t.label.unwrap())
            .collect();
        assert_eq!(l, ["0", "1e-4", "2e-4", "3e-4"]);
        let l: Vec<_> = linear(-2e5, 2e5, 4)
            .into_iter()
            .map(|t| t.label.unwrap())
            .collect();
        assert_eq!(l, ["-2e5", "-1e5", "0", "1e5", "2e5"]);
    }

    #[test]
    fn decades() {
        let t = log(-3.2, 0.5, 10);
        let l: Vec<_> = t.iter().filter_map(|t| t.label.clone()).collect();
        assert_eq!(l, ["1e-3", "1e-2", "1e-1", "1e0"]);
        assert!(t.iter().any(|t| t.label.is_none()));
        let narrow = log(0.1, 0.9, 10);
        assert!(narrow.iter().filter(|t| t.label.is_some()).count() >= 2);
    }
}
