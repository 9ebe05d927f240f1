//! Strong-Wolfe line search: argmin's Moré-Thuente search first (up to 100 trials, interval
//! tolerance 1e-14), then, if its end point does not satisfy the strong Wolfe conditions, a
//! Nocedal-Wright bracket and zoom (Alg. 3.5/3.6, bisection-safeguarded cubic interpolation;
//! up to 10 + 10 trials), as `docs/optimisers.md` describes.

use std::cell::{Cell, RefCell};

use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::{LineSearch, MoreThuenteLineSearch};

use super::{Objective, dot};

/// A point accepted by the line search.
#[derive(Debug, Clone)]
pub struct Accepted {
    /// Step length.
    pub alpha: f64,
    /// New parameters x0 + alpha p.
    pub x: Vec<f64>,
    /// Loss there.
    pub f: f64,
    /// Gradient there.
    pub g: Vec<f64>,
}

/// The last evaluation: (x, f(x), grad f(x)).
type Evaluation = (Vec<f64>, f64, Vec<f64>);

/// The objective as argmin sees it; caches the last evaluation because Moré-Thuente asks for
/// the cost and the gradient at the same point separately.
struct Wrapped<'a, 'o, O: Objective> {
    obj: &'a RefCell<&'o mut O>,
    last: RefCell<Option<Evaluation>>,
    evaluations: Cell<usize>,
}

impl<O: Objective> Wrapped<'_, '_, O> {
    fn eval(&self, x: &[f64]) -> (f64, Vec<f64>) {
        if let Some((lx, f, g)) = self.last.borrow().as_ref()
            && lx.as_slice() == x
        {
            return (*f, g.clone());
        }
        let mut g = vec![0.0; x.len()];
        let f = self.obj.borrow_mut().value_and_gradient(x, &mut g);
        self.evaluations.set(self.evaluations.get() + 1);
        *self.last.borrow_mut() = Some((x.to_vec(), f, g.clone()));
        (f, g)
    }
}

impl<O: Objective> CostFunction for Wrapped<'_, '_, O> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let (f, _) = self.eval(x);
        if f.is_finite() {
            Ok(f)
        } else {
            Err(argmin::core::Error::msg("non-finite loss"))
        }
    }
}

impl<O: Objective> Gradient for Wrapped<'_, '_, O> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, argmin::core::Error> {
        Ok(self.eval(x).1)
    }
}

/// Strong-Wolfe line search from (x0, f0, g0) along the descent direction p, first trial
/// `alpha0`. Returns None if both searches fail. `evaluations` counts objective calls.
#[allow(clippy::too_many_arguments)]
pub fn strong_wolfe<O: Objective>(
    obj: &mut O,
    x0: &[f64],
    f0: f64,
    g0: &[f64],
    p: &[f64],
    alpha0: f64,
    (c1, c2): (f64, f64),
    evaluations: &mut usize,
) -> Option<Accepted> {
    let d0 = dot(g0, p);
    let wolfe =
        |f: f64, g: &[f64], alpha: f64| f.is_finite() && f <= f0 + c1 * alpha * d0 && dot(g, p).abs() <= c2 * d0.abs();
    let at = |alpha: f64| x0.iter().zip(p).map(|(x, d)| x + alpha * d).collect::<Vec<f64>>();
    // 1. Moré-Thuente (argmin).
    let cell = RefCell::new(obj);
    let wrapped = Wrapped {
        obj: &cell,
        last: RefCell::new(None),
        evaluations: Cell::new(0),
    };
    let mut ls = MoreThuenteLineSearch::new()
        .with_c(c1, c2)
        .and_then(|l| l.with_width_tolerance(1e-14))
        .expect("constant line-search settings are valid");
    ls.search_direction(p.to_vec());
    let mt = ls.initial_step_length(alpha0).ok().and_then(|_| {
        Executor::new(wrapped, ls)
            .configure(|s| s.param(x0.to_vec()).gradient(g0.to_vec()).cost(f0).max_iters(100))
            .run()
            .ok()
    });
    if let Some(res) = mt {
        let st = res.state();
        *evaluations += res.problem.problem.as_ref().map_or(0, |w| w.evaluations.get());
        if let (Some(x), Some(g)) = (st.get_param(), st.get_gradient()) {
            let f = st.get_cost();
            let alpha = x.iter().zip(x0).zip(p).map(|((a, b), d)| (a - b) * d).sum::<f64>() / dot(p, p);
            if wolfe(f, g, alpha) {
                return Some(Accepted {
                    alpha,
                    x: x.clone(),
                    f,
                    g: g.clone(),
                });
            }
        }
    }
    // 2. Nocedal-Wright bracket and zoom.
    zoom(cell.into_inner(), f0, g0, p, alpha0, (c1, c2), evaluations, &at)
}

/// Nocedal-Wright Alg. 3.5 (bracketing) and 3.6 (zoom, cubic interpolation safeguarded by
/// bisection).
#[allow(clippy::too_many_arguments)]
fn zoom<O: Objective>(
    obj: &mut O,
    f0: f64,
    g0: &[f64],
    p: &[f64],
    alpha0: f64,
    (c1, c2): (f64, f64),
    evaluations: &mut usize,
    at: &dyn Fn(f64) -> Vec<f64>,
) -> Option<Accepted> {
    let d0 = dot(g0, p);
    let mut eval = |alpha: f64| {
        let x = at(alpha);
        let mut g = vec![0.0; x.len()];
        let f = obj.value_and_gradient(&x, &mut g);
        *evaluations += 1;
        (x, f, g)
    };
    let (mut a_prev, mut f_prev, mut d_prev) = (0.0, f0, d0);
    let mut a = alpha0;
    let mut bracket = None;
    for i in 0..10 {
        let (x, f, g) = eval(a);
        let d = dot(&g, p);
        if !f.is_finite() || f > f0 + c1 * a * d0 || (i > 0 && f >= f_prev) {
            bracket = Some((
                (a_prev, f_prev, d_prev),
                (a, if f.is_finite() { f } else { f64::MAX }, d),
            ));
            break;
        }
        if d.abs() <= c2 * d0.abs() {
            return Some(Accepted { alpha: a, x, f, g });
        }
        if d >= 0.0 {
            bracket = Some(((a, f, d), (a_prev, f_prev, d_prev)));
            break;
        }
        (a_prev, f_prev, d_prev) = (a, f, d);
        a *= 2.0;
    }
    let ((mut lo, mut f_lo, mut d_lo), (mut hi, mut f_hi, mut d_hi)) = bracket?;
    for _ in 0..10 {
        // Cubic interpolation of (lo, f_lo, d_lo), (hi, f_hi, d_hi); bisection if it falls outside
        // the middle 80% of the interval.
        let d1 = d_lo + d_hi - 3.0 * (f_lo - f_hi) / (lo - hi);
        let d2 = (d1 * d1 - d_lo * d_hi).max(0.0).sqrt() * (hi - lo).signum();
        let mut a = hi - (hi - lo) * (d_hi + d2 - d1) / (d_hi - d_lo + 2.0 * d2);
        let (left, right) = (lo.min(hi), lo.max(hi));
        if !a.is_finite() || a < left + 0.1 * (right - left) || a > right - 0.1 * (right - left) {
            a = 0.5 * (lo + hi);
        }
        let (x, f, g) = eval(a);
        let d = dot(&g, p);
        if !f.is_finite() || f > f0 + c1 * a * d0 || f >= f_lo {
            (hi, f_hi, d_hi) = (a, if f.is_finite() { f } else { f64::MAX }, d);
        } else {
            if d.abs() <= c2 * d0.abs() {
                return Some(Accepted { alpha: a, x, f, g });
            }
            if d * (hi - lo) >= 0.0 {
                (hi, f_hi, d_hi) = (lo, f_lo, d_lo);
            }
            (lo, f_lo, d_lo) = (a, f, d);
        }
    }
    None
}
