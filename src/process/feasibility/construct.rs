//! Constructive placements for the fit test (`feasibility::fit`): lattices (inscribed
//! square, square and staggered square layers, hexagonal hcp and fcc stackings) and rings
//! dropped layer by layer; the best one found, stopping at the first that places `cap`.

use super::{
    to_count, CentreRegion, Method, BUILD_TOL, MAX_LATTICE_ROWS, RINGS_MAX_BALLS,
    RINGS_MAX_RHO_OVER_D,
};
use crate::process::condition::Chamber;
use std::f64::consts::{PI, SQRT_2};

/// The centre region as the constructions use it: the exact radius and floor, and the
/// radius and height widened by BUILD_TOL d.
pub(super) struct Geo {
    d: f64,
    rho: f64,
    rho_b: f64,
    z0: f64,
    h_b: f64,
}

impl Geo {
    pub(super) fn new(d: f64, c: &Chamber) -> Geo {
        let r = CentreRegion::new(d, c);
        Geo {
            d,
            rho: r.radius_m,
            rho_b: r.radius_m + BUILD_TOL * d,
            z0: r.z_min_m,
            h_b: r.height_m() + BUILD_TOL * d,
        }
    }

    fn empty(&self) -> bool {
        !(self.rho_b >= 0.0 && self.h_b >= 0.0)
    }

    /// Layers `dz` apart from the floor up that fit.
    fn layers(&self, dz: f64) -> usize {
        to_count((self.h_b / dz).floor()).saturating_add(1)
    }
}

pub(super) struct Candidate {
    pub(super) method: Method,
    pub(super) variant: String,
    pub(super) count: usize,
    pub(super) plan: Plan,
}

pub(super) enum Plan {
    /// `m` x `m` square sites per layer, `layers` layers d apart.
    Inscribed { m: usize, layers: usize },
    /// Lattice with basis (d, 0), `a2`; layer k uses origin `origins[k % len]`.
    Lattice {
        a2: [f64; 2],
        origins: Vec<[f64; 2]>,
        dz: f64,
        layers: usize,
    },
    /// Positions already placed.
    Dropped(Vec<[f64; 3]>),
}

impl Plan {
    pub(super) fn positions(&self, g: &Geo, cap: usize) -> Vec<[f64; 3]> {
        let mut out: Vec<[f64; 3]> = Vec::new();
        match self {
            Plan::Inscribed { m, layers } => {
                let half = (*m as f64 - 1.0) * 0.5;
                'outer: for k in 0..*layers {
                    let z = g.z0 + k as f64 * g.d;
                    for i in 0..*m {
                        for j in 0..*m {
                            if out.len() >= cap {
                                break 'outer;
                            }
                            out.push([(i as f64 - half) * g.d, (j as f64 - half) * g.d, z]);
                        }
                    }
                }
            }
            Plan::Lattice {
                a2,
                origins,
                dz,
                layers,
            } => {
                for k in 0..*layers {
                    if out.len() >= cap {
                        break;
                    }
                    let z = g.z0 + k as f64 * dz;
                    let o = origins[k % origins.len()];
                    disc_sites(g.d, *a2, o, g.rho_b, |x, y| {
                        if out.len() >= cap {
                            return false;
                        }
                        out.push([x, y, z]);
                        true
                    });
                }
            }
            Plan::Dropped(p) => out.extend(p.iter().take(cap)),
        }
        out
    }
}

/// Row j of the lattice {o + i (d, 0) + j a2} inside the disc of radius `rho`: its y, the
/// x of i = 0, and the range of i (empty when lo > hi).
fn row(d: f64, a2: [f64; 2], o: [f64; 2], rho: f64, j: i64) -> (f64, f64, i64, i64) {
    let y = o[1] + j as f64 * a2[1];
    let x0 = o[0] + j as f64 * a2[0];
    let w2 = rho * rho - y * y;
    if w2 < 0.0 {
        return (y, x0, 1, 0);
    }
    let w = w2.sqrt();
    let lo = ((-w - x0) / d).ceil() as i64;
    let hi = ((w - x0) / d).floor() as i64;
    (y, x0, lo, hi)
}

fn rows(a2: [f64; 2], o: [f64; 2], rho: f64) -> (i64, i64) {
    (
        ((-rho - o[1]) / a2[1]).ceil() as i64,
        ((rho - o[1]) / a2[1]).floor() as i64,
    )
}

/// Number of lattice sites in the disc, row by row.
fn count_disc_sites(d: f64, a2: [f64; 2], o: [f64; 2], rho: f64) -> usize {
    let (j0, j1) = rows(a2, o, rho);
    let mut n = 0usize;
    for j in j0..=j1 {
        let (_, _, lo, hi) = row(d, a2, o, rho, j);
        if hi >= lo {
            n += (hi - lo + 1) as usize;
        }
    }
    n
}

/// Visit the lattice sites in the disc (the same sites as `count_disc_sites`) until `f`
/// returns false.
fn disc_sites(d: f64, a2: [f64; 2], o: [f64; 2], rho: f64, mut f: impl FnMut(f64, f64) -> bool) {
    let (j0, j1) = rows(a2, o, rho);
    for j in j0..=j1 {
        let (y, x0, lo, hi) = row(d, a2, o, rho, j);
        for i in lo..=hi {
            if !f(x0 + i as f64 * d, y) {
                return;
            }
        }
    }
}

fn fmt_offset(o: [f64; 2], d: f64) -> String {
    format!("origin ({:.3} d, {:.3} d)", o[0] / d, o[1] / d)
}

/// Sum over `layers` layers of `counts[k % len]`.
fn cyclic_total(counts: &[usize], layers: usize) -> usize {
    let p = counts.len();
    let full: usize = counts.iter().sum();
    let mut n = (layers / p).saturating_mul(full);
    for c in counts.iter().take(layers % p) {
        n = n.saturating_add(*c);
    }
    n
}

/// The constructions in order of cost; returns the first that places >= `cap` balls, else
/// the one that places most. None when the centre region is empty.
pub(super) fn best_construction(d: f64, chamber: &Chamber, cap: usize) -> Option<Candidate> {
    let g = Geo::new(d, chamber);
    if g.empty() {
        return None;
    }
    let mut best: Option<Candidate> = None;
    // Keeps the larger count; true when `c` reaches the cap (stop looking).
    let mut offer = |c: Candidate| -> bool {
        let done = c.count >= cap;
        if best.as_ref().is_none_or(|b| c.count > b.count) {
            best = Some(c);
        }
        done
    };
    let mut done = offer(inscribed_square(&g));
    if !done && 2.0 * g.rho_b / g.d <= MAX_LATTICE_ROWS {
        let lattices = square_layers(&g).into_iter().chain(hex_layers(&g));
        for c in lattices {
            if offer(c) {
                done = true;
                break;
            }
        }
    }
    if !done && g.rho <= RINGS_MAX_RHO_OVER_D * g.d {
        'rings: for (name, template, k0) in ring_templates(&g) {
            for c in ring_stacks(&g, &name, &template, k0, cap) {
                if offer(c) {
                    break 'rings;
                }
            }
        }
    }
    best
}

/// The largest square inscribed in the centre disc, m x m per layer, layers d apart: O(1).
fn inscribed_square(g: &Geo) -> Candidate {
    let m = to_count((SQRT_2 * g.rho_b / g.d).floor()).saturating_add(1);
    let layers = g.layers(g.d);
    Candidate {
        method: Method::InscribedSquare,
        variant: format!("{m} x {m} per layer, {layers} layers"),
        count: to_count(layers as f64 * (m as f64) * (m as f64)),
        plan: Plan::Inscribed { m, layers },
    }
}

/// Square layers d apart (three origins), then square layers d/sqrt(2) apart, alternately
/// shifted by (d/2, d/2) (two origins, the fuller layer first).
fn square_layers(g: &Geo) -> Vec<Candidate> {
    let d = g.d;
    let sq = [0.0, d];
    let mut out = Vec::new();
    let layers = g.layers(d);
    for o in [[0.0, 0.0], [0.5 * d, 0.0], [0.5 * d, 0.5 * d]] {
        let n = count_disc_sites(d, sq, o, g.rho_b);
        out.push(Candidate {
            method: Method::SquareLayers,
            variant: fmt_offset(o, d),
            count: layers.saturating_mul(n),
            plan: Plan::Lattice {
                a2: sq,
                origins: vec![o],
                dz: d,
                layers,
            },
        });
    }
    let dz = d / SQRT_2;
    let layers = g.layers(dz);
    for o in [[0.0, 0.0], [0.5 * d, 0.0]] {
        let o2 = [o[0] + 0.5 * d, o[1] + 0.5 * d];
        let (n1, n2) = (
            count_disc_sites(d, sq, o, g.rho_b),
            count_disc_sites(d, sq, o2, g.rho_b),
        );
        let (first, second, a, b) = if n1 >= n2 {
            (o, o2, n1, n2)
        } else {
            (o2, o, n2, n1)
        };
        out.push(Candidate {
            method: Method::SquareStaggered,
            variant: fmt_offset(first, d),
            count: cyclic_total(&[a, b], layers),
            plan: Plan::Lattice {
                a2: sq,
                origins: vec![first, second],
                dz,
                layers,
            },
        });
    }
    out
}

/// Hexagonal layers d sqrt(2/3) apart from four origins, each stacked ABAB (hcp, the two
/// fullest of the positions A, B, C) and then ABC (fcc, from the best start).
fn hex_layers(g: &Geo) -> Vec<Candidate> {
    let d = g.d;
    let hex = [0.5 * d, 0.5 * 3f64.sqrt() * d];
    let dz = d * (2.0f64 / 3.0).sqrt();
    let layers = g.layers(dz);
    let shift_b = [0.5 * d, 0.5 * d / 3f64.sqrt()];
    let mut out = Vec::new();
    for o in [
        [0.0, 0.0],
        [0.5 * d, 0.0],
        [0.25 * d, 0.0],
        [0.25 * d, 0.25 * d / 3f64.sqrt()],
    ] {
        let pos: Vec<[f64; 2]> = (0..3)
            .map(|s| [o[0] + s as f64 * shift_b[0], o[1] + s as f64 * shift_b[1]])
            .collect();
        let n: Vec<usize> = pos
            .iter()
            .map(|p| count_disc_sites(d, hex, *p, g.rho_b))
            .collect();
        // ABAB with the two fullest positions (any two differ by a stacking shift).
        let mut order = [0usize, 1, 2];
        order.sort_by(|a, b| n[*b].cmp(&n[*a]));
        let (p1, p2) = (order[0], order[1]);
        out.push(Candidate {
            method: Method::HexHcp,
            variant: format!("{}, positions {}{}", fmt_offset(o, d), abc(p1), abc(p2)),
            count: cyclic_total(&[n[p1], n[p2]], layers),
            plan: Plan::Lattice {
                a2: hex,
                origins: vec![pos[p1], pos[p2]],
                dz,
                layers,
            },
        });
        // ABC, from the best of the three starting positions.
        let start = (0..3)
            .max_by_key(|s| cyclic_total(&[n[*s], n[(*s + 1) % 3], n[(*s + 2) % 3]], layers))
            .unwrap_or(0);
        let seq = [start, (start + 1) % 3, (start + 2) % 3];
        out.push(Candidate {
            method: Method::HexFcc,
            variant: format!(
                "{}, positions {}{}{}",
                fmt_offset(o, d),
                abc(seq[0]),
                abc(seq[1]),
                abc(seq[2])
            ),
            count: cyclic_total(&[n[seq[0]], n[seq[1]], n[seq[2]]], layers),
            plan: Plan::Lattice {
                a2: hex,
                origins: seq.iter().map(|s| pos[*s]).collect(),
                dz,
                layers,
            },
        });
    }
    out
}

/// One ring template dropped layer by layer, each layer turned by one of four angles
/// (lazily: each stack is built only when asked for).
fn ring_stacks<'a>(
    g: &'a Geo,
    name: &'a str,
    template: &'a [[f64; 2]],
    k0: usize,
    cap: usize,
) -> impl Iterator<Item = Candidate> + 'a {
    let k = k0.max(1) as f64;
    [
        ("half a step", PI / k),
        ("a third of a step", 2.0 * PI / (3.0 * k)),
        ("a quarter step", PI / (2.0 * k)),
        ("none", 0.0),
    ]
    .into_iter()
    .map(move |(aname, alpha)| {
        let p = drop_layers(g, template, alpha, cap.min(RINGS_MAX_BALLS));
        Candidate {
            method: Method::Rings,
            variant: format!("{name}, each layer turned by {aname}"),
            count: p.len(),
            plan: Plan::Dropped(p),
        }
    })
}

fn abc(i: usize) -> char {
    ['A', 'B', 'C'][i % 3]
}

/// Most balls on a ring of radius r whose neighbours are >= d apart (1 when 2r < d).
fn ring_count(r: f64, d: f64) -> usize {
    let ok = |k: usize| k == 1 || 2.0 * r * (PI / k as f64).sin() >= d * (1.0 - 0.5 * BUILD_TOL);
    if 2.0 * r < d * (1.0 - 0.5 * BUILD_TOL) {
        return 1;
    }
    let s = (d / (2.0 * r)).min(1.0);
    let mut k = to_count((PI / s.asin()).floor()).max(2);
    while k > 2 && !ok(k) {
        k -= 1;
    }
    while ok(k + 1) {
        k += 1;
    }
    k
}

fn ring(r: f64, k: usize, out: &mut Vec<[f64; 2]>) {
    for i in 0..k {
        let a = 2.0 * PI * i as f64 / k as f64;
        out.push([r * a.cos(), r * a.sin()]);
    }
}

/// Layer templates of the ring construction: (name, xy points, balls on the outer ring).
fn ring_templates(g: &Geo) -> Vec<(String, Vec<[f64; 2]>, usize)> {
    let (d, rho) = (g.d, g.rho.max(0.0));
    let k0 = ring_count(rho, d);
    let mut out = Vec::new();
    if 2.0 * rho < d {
        // One ball per layer, against the wall.
        out.push(("one ball at the wall".to_string(), vec![[rho, 0.0]], 1));
        return out;
    }
    let mut full = Vec::new();
    let mut r = rho;
    let mut rings = 0;
    while r >= 0.5 * d * (1.0 - 0.5 * BUILD_TOL) {
        ring(r, ring_count(r, d), &mut full);
        rings += 1;
        r -= d;
    }
    if rings > 1 {
        out.push((format!("{rings} concentric rings"), full.clone(), k0));
    }
    if r >= 0.0 {
        let mut with_axis = full.clone();
        with_axis.push([0.0, 0.0]);
        out.push((
            format!("{rings} concentric rings and one on the axis"),
            with_axis,
            k0,
        ));
    }
    let mut outer = Vec::new();
    ring(rho, k0, &mut outer);
    out.push((format!("one ring of {k0}"), outer, k0));
    if k0 >= 3 {
        let mut fewer = Vec::new();
        ring(rho, k0 - 1, &mut fewer);
        out.push((format!("one ring of {}", k0 - 1), fewer, k0 - 1));
    }
    out
}

/// Stack copies of `template`, copy t turned by t * alpha, dropping every ball to the
/// lowest height (>= the floor) that clears every ball already placed; balls that would
/// end above the centre region are left out. Stops at `cap` balls or after four copies in
/// a row that place nothing.
fn drop_layers(g: &Geo, template: &[[f64; 2]], alpha: f64, cap: usize) -> Vec<[f64; 3]> {
    let d = g.d;
    let d2 = d * d;
    // Horizontal distances within the build tolerance of d need no vertical offset.
    let free2 = (d * (1.0 - BUILD_TOL)).powi(2);
    let z_top = g.z0 + g.h_b;
    let mut placed: Vec<[f64; 3]> = Vec::new();
    let mut empty_run = 0;
    let mut t = 0usize;
    while placed.len() < cap && empty_run < 4 && t < 100_000 {
        let (s, c) = (t as f64 * alpha).sin_cos();
        let mut added = 0;
        for p in template {
            if placed.len() >= cap {
                break;
            }
            let (x, y) = (c * p[0] - s * p[1], s * p[0] + c * p[1]);
            let mut z = g.z0;
            for q in &placed {
                let hd2 = (x - q[0]).powi(2) + (y - q[1]).powi(2);
                if hd2 < free2 {
                    z = z.max(q[2] + (d2 - hd2).max(0.0).sqrt());
                }
            }
            if z <= z_top {
                placed.push([x, y, z]);
                added += 1;
            }
        }
        empty_run = if added == 0 { empty_run + 1 } else { 0 };
        t += 1;
    }
    placed
}
