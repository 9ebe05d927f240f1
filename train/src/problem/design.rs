//! The collocation design of a problem: interior Latin-hypercube points per vessel, uniform
//! times at every vessel end and at the cuff site, and the per-point constant tensors.

use burn::tensor::{Device, Tensor};
use hemopinn_models::Tree;
use hemopinn_models::tube_law::ReymondConstants;
use rand::SeedableRng;
use rand::seq::SliceRandom;

use super::pwv;
use super::scales::Scales;
use super::settings::Settings;
use crate::network::{Inputs, Points, Shape, tensor};
use crate::physics::Wall;

/// Interior points of a design given explicitly, per vessel: (xi, t / period) in [0, 1)^2.
pub(super) type Interior = Vec<Vec<(f64, f64)>>;

/// Per-point constant tensors of the batch.
#[derive(Clone)]
pub(super) struct Batch {
    pub(super) inputs: Inputs,
    pub(super) points: Points,
    pub(super) n_interior: usize,
    pub(super) n_boundary: usize,
    /// (vessel, first row) of every interior station: the boundary times at one position
    /// inside a long vessel ([`stations_along`]), in vessel order.
    pub(super) stations: Vec<(usize, usize)>,
    pub(super) cuff_start: usize,
    pub(super) n_cuff: usize,
    pub(super) wall: Wall,
    pub(super) u_offset: Tensor<2>,
    pub(super) u_scale: Tensor<2>,
    pub(super) template: Tensor<2>,
    pub(super) fourier: [Tensor<2>; 2],
    /// Per outlet: its wave correction and the wave's rate at the boundary times (nb x 1, Pa and
    /// Pa/s, scaled with the tree's inflow pulse, before lambda_u); `None` without one.
    pub(super) waves: Vec<Option<[Tensor<2>; 2]>>,
}

impl Batch {
    /// The batch as two parts that together hold each row once: the first `h` interior
    /// points (their PDE residuals only), and the rest of the interior with every boundary,
    /// station and cuff row. A loss term is a sum over rows, so the two parts' sums add up to
    /// the whole batch's, and they can be evaluated on two threads. `h` is at most the number
    /// of interior points.
    pub(super) fn halves(&self, h: usize) -> [Batch; 2] {
        debug_assert!(h <= self.n_interior);
        let n = self.points.t.len();
        let first = Batch {
            n_interior: h,
            n_boundary: 0,
            stations: vec![],
            cuff_start: h,
            n_cuff: 0,
            ..self.rows(0, h)
        };
        let rest = Batch {
            n_interior: self.n_interior - h,
            n_boundary: self.n_boundary,
            stations: self.stations.iter().map(|&(v, row)| (v, row - h)).collect(),
            cuff_start: self.cuff_start - h,
            n_cuff: self.n_cuff,
            ..self.rows(h, n - h)
        };
        [first, rest]
    }

    /// Rows `start..start + len` of every per-point tensor (the counts and row indices are
    /// the caller's to set).
    fn rows(&self, start: usize, len: usize) -> Batch {
        let cut = |t: &Tensor<2>| t.clone().narrow(0, start, len);
        let range = start..start + len;
        let points = Points {
            vessel: self.points.vessel[range.clone()].to_vec(),
            xi: self.points.xi[range.clone()].to_vec(),
            t: self.points.t[range].to_vec(),
            ..self.points.clone()
        };
        Batch {
            inputs: self.inputs.rows(start, len),
            points,
            n_interior: 0,
            n_boundary: 0,
            stations: vec![],
            cuff_start: 0,
            n_cuff: 0,
            wall: Wall {
                a_ref: cut(&self.wall.a_ref),
                a_ref_x: cut(&self.wall.a_ref_x),
                inv_k: cut(&self.wall.inv_k),
                ..self.wall.clone()
            },
            u_offset: cut(&self.u_offset),
            u_scale: cut(&self.u_scale),
            template: self.template.clone(),
            fourier: self.fourier.clone(),
            waves: self.waves.clone(),
        }
    }
}

/// Interior stations of a vessel of length `length_m`: positions k / (n + 1), k = 1..n, with
/// n = ceil(L / L0) - 1, so that no stretch between two positions at which the cycle-mean flow
/// is balanced (the ends and these) is longer than L0 = 0.1 m. Only the arm vessels of
/// `reymond8` (0.42 and 0.24 m) have any.
pub(super) fn stations_along(length_m: f64) -> usize {
    ((length_m / crate::physics::L0_M).ceil() as usize).saturating_sub(1)
}

/// The `nb` boundary times of a cycle of `period` s: the midpoints of equal intervals.
pub(super) fn boundary_times(period: f64, nb: usize) -> Vec<f64> {
    (0..nb).map(|j| (j as f64 + 0.5) * period / nb as f64).collect()
}

/// Per outlet of `tree`: its wave correction and the wave's rate at times `tb` (Pa, Pa/s),
/// scaled with the tree's inflow pulse as the forward solver scales them (lambda_u is applied in
/// the loss); `None` without one.
pub(super) fn wave_columns(tree: &Tree, tb: &[f64]) -> Vec<Option<[Vec<f64>; 2]>> {
    tree.windkessels
        .iter()
        .zip(tree.wave_scales())
        .map(|(wk, scale)| {
            wk.wave.as_ref().map(|c| {
                let (p, rate): (Vec<f64>, Vec<f64>) = tb
                    .iter()
                    .map(|&tj| {
                        let (p, r) = c.value_and_rate(tj);
                        (scale * p, scale * r)
                    })
                    .unzip();
                [p, rate]
            })
        })
        .collect()
}

/// Latin hypercube in [0, 1)^2: n points, one per row and column stratum, jittered.
fn latin_hypercube(n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<(f64, f64)> {
    use rand::Rng;
    let mut cols: Vec<usize> = (0..n).collect();
    cols.shuffle(rng);
    (0..n)
        .map(|i| {
            let a = (i as f64 + rng.random::<f64>()) / n as f64;
            let b = (cols[i] as f64 + rng.random::<f64>()) / n as f64;
            (a, b)
        })
        .collect()
}

/// The interior points of `settings`' design: a Latin hypercube of `interior_points` per
/// vessel from its seed.
pub(super) fn latin_interior(vessels: usize, settings: &Settings) -> Interior {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed ^ 0x5eed_c011_0ca7);
    (0..vessels)
        .map(|_| latin_hypercube(settings.interior_points, &mut rng))
        .collect()
}

/// The batch of a design: `interior` points per vessel (vessel order), then the boundary
/// times, stations and cuff times of `settings`.
#[allow(clippy::too_many_arguments)]
pub(super) fn build_batch(
    tree: &Tree,
    shape: &Shape,
    settings: &Settings,
    interior: &Interior,
    scales: &Scales,
    cuff: (usize, f64),
    law: ReymondConstants,
    period: f64,
    device: &Device,
) -> Batch {
    let nv = tree.vessels.len();
    let (mut vessel, mut xi, mut t) = (vec![], vec![], vec![]);
    for (v, points) in interior.iter().enumerate() {
        for &(a, b) in points {
            vessel.push(v);
            xi.push(a);
            t.push(b * period);
        }
    }
    let n_interior = vessel.len();
    let nb = settings.boundary_times;
    let tb = boundary_times(period, nb);
    for v in 0..nv {
        for end in [0.0, 1.0] {
            for &tj in &tb {
                vessel.push(v);
                xi.push(end);
                t.push(tj);
            }
        }
    }
    let mut stations = vec![];
    for (v, vv) in tree.vessels.iter().enumerate() {
        let n = stations_along(vv.length_m);
        for k in 1..=n {
            stations.push((v, vessel.len()));
            for &tj in &tb {
                vessel.push(v);
                xi.push(k as f64 / (n + 1) as f64);
                t.push(tj);
            }
        }
    }
    let cuff_start = vessel.len();
    for j in 0..settings.cuff_times {
        vessel.push(cuff.0);
        xi.push(cuff.1);
        t.push(j as f64 * period / settings.cuff_times as f64);
    }
    let n = vessel.len();
    let rho = tree.blood.density_kg_m3;
    let prec = settings.precision;
    let col = |f: &dyn Fn(usize) -> f64| tensor((0..n).map(f).collect(), [n, 1], device, prec);
    let wall = Wall {
        a_ref: col(&|i| tree.vessels[vessel[i]].area_at(xi[i] * tree.vessels[vessel[i]].length_m)),
        a_ref_x: col(&|i| {
            let v = &tree.vessels[vessel[i]];
            let r = v.radius_at(xi[i] * v.length_m);
            2.0 * std::f64::consts::PI * r * (v.radius_distal_m - v.radius_proximal_m) / v.length_m
        }),
        inv_k: col(&|i| 1.0 / (rho * pwv(tree, vessel[i]).powi(2))),
        law,
        rho,
        alpha: tree.profile.alpha,
        kr: tree.profile.friction_m2_s(&tree.blood),
    };
    let u_offset = col(&|i| scales.u_offset_m_s[vessel[i]]);
    let u_scale = col(&|i| scales.u_scale_m_s[vessel[i]]);
    let template = tensor(tb.iter().map(|&tj| tree.inflow.at(tj)).collect(), [nb, 1], device, prec);
    let m = settings.outlet_harmonics;
    let w = 2.0 * std::f64::consts::PI / period;
    let (mut f, mut ft) = (vec![0.0; nb * (2 * m + 1)], vec![0.0; nb * (2 * m + 1)]);
    for (j, &tj) in tb.iter().enumerate() {
        let row = j * (2 * m + 1);
        f[row] = 1.0;
        for k in 1..=m {
            let (s, c) = (k as f64 * w * tj).sin_cos();
            f[row + 2 * k - 1] = c;
            f[row + 2 * k] = s;
            ft[row + 2 * k - 1] = -(k as f64) * w * s;
            ft[row + 2 * k] = k as f64 * w * c;
        }
    }
    let waves = wave_columns(tree, &tb)
        .into_iter()
        .map(|w| w.map(|cols| cols.map(|v| tensor(v, [nb, 1], device, prec))))
        .collect();
    let pts = Points {
        vessel,
        xi,
        t,
        length_m: tree.vessels.iter().map(|v| v.length_m).collect(),
        period_s: period,
    };
    Batch {
        inputs: Inputs::new(shape, &pts, device, prec),
        points: pts,
        n_interior,
        n_boundary: 2 * nv * nb,
        stations,
        cuff_start,
        n_cuff: settings.cuff_times,
        wall,
        u_offset,
        u_scale,
        template,
        fourier: [
            tensor(f, [nb, 2 * m + 1], device, prec),
            tensor(ft, [nb, 2 * m + 1], device, prec),
        ],
        waves,
    }
}
