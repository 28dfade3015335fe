//! Recording of contacts with the top inner surface (the substrate), the bottom and
//! between balls: per-step contact stress, per-impact peak values and kinetic energy at
//! collision, histograms, and ball snapshots for the motion figure.

use super::stats::LogHistogram;
use crate::dem::frame::FrameMotion;
use crate::dem::law::ContactLaw;
use crate::dem::stress::AreaDefinition;
use crate::dem::walls::WallRole;
use crate::dem::world::StepView;
use crate::dem::World;
use serde::{Deserialize, Serialize};

/// Stress histograms span 1 MPa .. 1e7 MPa (in Pa: 1e6 .. 1e13), 70 bins a decade.
pub const HIST_LOG10_MIN_PA: f64 = 6.0;
pub const HIST_LOG10_MAX_PA: f64 = 13.0;
pub const HIST_BINS: usize = 490;

/// One completed impact (contact episode with compressive normal force).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Impact {
    pub ball: u32,
    pub onset_s: f64,
    /// Normal approach speed of the contact point relative to the wall at onset (m/s).
    pub vn_onset_m_per_s: f64,
    /// Translational kinetic energy of the ball at onset, chamber (relative) frame (J).
    pub ke_rel_j: f64,
    /// The same in the lab frame (ball velocity + chamber velocity) (J).
    pub ke_lab_j: f64,
    pub peak_force_n: f64,
    /// Peak stress (Pa) for each area definition, in `AreaDefinition::ALL` order.
    pub peak_stress_pa: [f64; 3],
    pub duration_s: f64,
    /// Contact point at onset in the chamber frame (the ball centre's x, y: the walls
    /// are horizontal planes), m.
    pub x_m: f64,
    pub y_m: f64,
    /// Hertz contact radius at the peak force, a = (3 F R* / (4 E*))^(1/3) (Johnson 1985,
    /// eq. 4.22), or on a yielding substrate the law's contact radius at the largest
    /// overlap, sqrt(R* delta_max): the footprint of the impact on the wall, m.
    pub contact_radius_m: f64,
    /// Largest mean contact pressure F / (pi a^2) with the law's contact radius (Pa):
    /// capped at p_y on a yielding substrate; the hertz_overlap peak stress otherwise.
    #[serde(default)]
    pub peak_mean_pressure_pa: f64,
    /// Permanent indentation and plastic work the impact left (yielding substrate; else 0).
    #[serde(default)]
    pub plastic_depth_m: f64,
    #[serde(default)]
    pub plastic_work_j: f64,
}

impl Impact {
    /// Whether the impact counts in a statistics window starting at `t0_s`: its onset
    /// lies in it. Every windowed output and checkpoint trimming use this one test.
    pub fn in_window(&self, t0_s: f64) -> bool {
        self.onset_s >= t0_s
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Active {
    on: bool,
    onset_s: f64,
    vn: f64,
    ke_rel: f64,
    ke_lab: f64,
    peak_f: f64,
    peak_s: [f64; 3],
    x: f64,
    y: f64,
    /// Largest overlap and mean contact pressure so far (yielding substrate).
    #[serde(default)]
    peak_delta: f64,
    /// The contact's largest overlap before this impact when it began on the unloading
    /// branch of an earlier one (the force had vanished at the dent without separation):
    /// its plastic work is not counted again.
    #[serde(default)]
    base_dmax: f64,
    #[serde(default)]
    peak_p: f64,
}

/// What every ball's update of one step shares: the wall's law, whether it yields, the
/// chamber's motion (its lab velocity is evaluated at an impact's onset only: a sine per
/// step was ~1 % of a vibration step), whether the step is in the statistics window.
#[derive(Clone, Copy)]
struct StepIn<'a> {
    law: &'a ContactLaw,
    yields: bool,
    frame: &'a FrameMotion,
    in_window: bool,
}

/// Recorder for one wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallRecorder {
    pub role: WallRole,
    pub wall_index: usize,
    active: Vec<Active>,
    pub impacts: Vec<Impact>,
    /// Per contact per step stress histograms inside the statistics window, per area definition.
    pub samples: Vec<LogHistogram>,
    /// [`StepView::neighbor_builds`] at the last update: between list builds only the world's
    /// wall candidates can touch the wall or end a contact (0 after a restore: full scan).
    #[serde(skip)]
    seen_builds: SeenBuilds,
    /// This step's samples, per touching contact in ball order, completed and added to
    /// the histograms at the end of the update: the force-based stresses' cube roots eight
    /// at a time (`process::cbrt`, the bits of `f64::cbrt`), then histogram by histogram
    /// (each histogram's additions in the same order as one by one, so the same sums; its
    /// bins and running values stay in registers: 3 histograms touched per contact were
    /// the recorder's main cost).
    #[serde(skip)]
    step_samples: StepSamples,
}

/// Transient per-step buffers: equal whatever they hold (scratch of an update).
#[derive(Clone, Debug, Default)]
struct StepSamples {
    samples: Vec<Sample>,
    /// The step's force-based radii (cube roots of their a^3).
    roots: Vec<f64>,
}

impl PartialEq for StepSamples {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// One touching contact's samples of a step in the window: the ball, its normal force,
/// a^3 of its force-based radius (rooted with the step's others, [`crate::process::cbrt`])
/// and its stress per area definition (the force-based one once rooted).
#[derive(Clone, Copy, Debug)]
struct Sample {
    ball: u32,
    force_n: f64,
    radius_cubed_m3: f64,
    stress_pa: [f64; 3],
}

/// [`AreaDefinition::ForceHertz`]'s place in [`AreaDefinition::ALL`].
const FORCE_HERTZ: usize = 2;
const _: () = assert!(matches!(
    AreaDefinition::ALL[FORCE_HERTZ],
    AreaDefinition::ForceHertz
));

/// Transient cache key: never part of a recorder's value (equal whatever it holds).
#[derive(Clone, Copy, Debug, Default)]
struct SeenBuilds(u64);

impl PartialEq for SeenBuilds {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl WallRecorder {
    pub fn new(role: WallRole, wall_index: usize, balls: usize) -> Self {
        WallRecorder {
            role,
            wall_index,
            active: vec![Active::default(); balls],
            impacts: Vec::new(),
            samples: (0..3)
                .map(|_| LogHistogram::new(HIST_LOG10_MIN_PA, HIST_LOG10_MAX_PA, HIST_BINS))
                .collect(),
            seen_builds: SeenBuilds(0),
            step_samples: StepSamples {
                samples: Vec::with_capacity(balls),
                roots: Vec::with_capacity(balls),
            },
        }
    }

    /// Feed one step, read through its view (also a step taken ahead). `frame` is the
    /// chamber's motion; `in_window` selects whether per-step samples enter the
    /// histograms.
    pub fn update(&mut self, w: &StepView, frame: &FrameMotion, in_window: bool) {
        // The wall's law once per step, not per candidate.
        let law = *w.wall_law_of(self.wall_index);
        let step = StepIn {
            law: &law,
            yields: law.model().yields(),
            frame,
            in_window,
        };
        let builds = w.neighbor_builds();
        if builds != self.seen_builds.0 {
            // The candidate list changed: visit every ball once (same order, same result).
            self.seen_builds = SeenBuilds(builds);
            for i in 0..w.n_balls() {
                self.update_ball(w, i, &step);
            }
        } else {
            for &i in w.wall_candidates(self.wall_index) {
                self.update_ball(w, i as usize, &step);
            }
        }
        let StepSamples {
            samples: buf,
            roots,
        } = &mut self.step_samples;
        if !buf.is_empty() {
            // The force-based stresses: the step's cube roots at once, then each peak.
            roots.clear();
            roots.extend(buf.iter().map(|s| s.radius_cubed_m3));
            crate::process::cbrt::cbrt_in_place(roots);
            for (s, &a) in buf.iter_mut().zip(roots.iter()) {
                let sf = AreaDefinition::force_hertz_stress_of_radius(s.force_n, a);
                s.stress_pa[FORCE_HERTZ] = sf;
                let p = &mut self.active[s.ball as usize].peak_s[FORCE_HERTZ];
                *p = p.max(sf);
            }
            for (d, h) in self.samples.iter_mut().enumerate() {
                for s in buf.iter() {
                    h.add(s.stress_pa[d]);
                }
            }
            buf.clear();
        }
    }

    #[inline]
    fn update_ball(&mut self, w: &StepView, i: usize, step: &StepIn) {
        let StepIn {
            law,
            yields,
            frame,
            in_window,
        } = *step;
        let nw = w.n_walls();
        let t = w.time_s();
        let k = i * nw + self.wall_index;
        let ws = w.walls_state();
        let (delta, f) = (ws.overlap[k], ws.fn_n[k]);
        let a = &mut self.active[i];
        if delta > 0.0 && f > 0.0 {
            let (r, m) = (w.radius(i), w.mass(i));
            let (r_eff, _) = law.radii(r, f64::INFINITY);
            if !a.on {
                let v = w.step_velocity(i);
                let x = w.step_position(i);
                let mut vl = v;
                vl.z += frame.velocity(t);
                *a = Active {
                    on: true,
                    onset_s: t,
                    vn: -ws.vn[k],
                    ke_rel: 0.5 * m * v.norm_squared(),
                    ke_lab: 0.5 * m * vl.norm_squared(),
                    peak_f: 0.0,
                    peak_s: [0.0; 3],
                    x: x.x,
                    y: x.y,
                    peak_delta: 0.0,
                    peak_p: 0.0,
                    base_dmax: match ws.dmax[k] {
                        dm if dm > delta => dm,
                        _ => 0.0,
                    },
                };
            }
            if yields {
                // The mean pressure on the law's contact radius, of its current branch.
                let dmax = ws.dmax[k];
                let ac = law.model().contact_radius(law, delta, dmax, r_eff);
                if ac > 0.0 {
                    a.peak_p = a.peak_p.max(f / (std::f64::consts::PI * ac * ac));
                }
                a.peak_delta = a.peak_delta.max(delta);
            }
            // Outside the window only the peaks are kept. A stress that rises with the
            // force alone (the force-based one, ~F^(1/3)) cannot raise its peak below the
            // running peak force by more than its rounding error: skipped (its cbrt was
            // ~3 % of a 125-ball step). The 1e-9 margin covers the few ulp of the computed value,
            // so the peaks keep their bits.
            let below_peak = f < a.peak_f * (1.0 - 1e-9);
            a.peak_f = a.peak_f.max(f);
            let mut sample = [0.0; 3];
            for (d, def) in AreaDefinition::ALL.iter().enumerate() {
                if !in_window && below_peak && def.rises_with_force_only() {
                    continue;
                }
                if in_window && d == FORCE_HERTZ {
                    // Its cube root and peak at the end of the update, with the step's others.
                    continue;
                }
                let s = def.stress(delta, f, r, r_eff, delta, law.e_star_pa);
                a.peak_s[d] = a.peak_s[d].max(s);
                sample[d] = s;
            }
            if in_window {
                self.step_samples.samples.push(Sample {
                    ball: i as u32,
                    force_n: f,
                    radius_cubed_m3: AreaDefinition::force_hertz_radius_cubed(
                        f,
                        r_eff,
                        law.e_star_pa,
                    ),
                    stress_pa: sample,
                });
            }
        } else if a.on {
            let (r_eff, _) = law.radii(w.radius(i), f64::INFINITY);
            let (contact_radius_m, peak_mean_pressure_pa, plastic) = if yields {
                let dm = a.peak_delta.max(a.base_dmax);
                let mut pl = law.plastic(r_eff, dm);
                pl.work_j -= law.plastic(r_eff, a.base_dmax).work_j;
                (law.model().contact_radius(law, dm, dm, r_eff), a.peak_p, pl)
            } else {
                (
                    (3.0 * a.peak_f * r_eff / (4.0 * law.e_star_pa)).cbrt(),
                    a.peak_s[0],
                    Default::default(),
                )
            };
            self.impacts.push(Impact {
                ball: i as u32,
                onset_s: a.onset_s,
                vn_onset_m_per_s: a.vn,
                ke_rel_j: a.ke_rel,
                ke_lab_j: a.ke_lab,
                peak_force_n: a.peak_f,
                peak_stress_pa: a.peak_s,
                duration_s: t - a.onset_s,
                x_m: a.x,
                y_m: a.y,
                contact_radius_m,
                peak_mean_pressure_pa,
                plastic_depth_m: plastic.depth_m,
                plastic_work_j: plastic.work_j,
            });
            a.on = false;
        }
    }
}

/// Positions of every ball at one phase of a vibration cycle (chamber frame) and the
/// chamber's lab position, for the motion figure (paper Fig. 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub time_s: f64,
    /// Phase in the cycle, 0..1 (0 = chamber at mid stroke moving up).
    pub phase: f64,
    pub chamber_z_m: f64,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub z_m: Vec<f64>,
}

/// Everything recorded during vibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    pub top: WallRecorder,
    pub bottom: WallRecorder,
    pub ball_ball_onsets: u64,
    pub ball_ball_ke_j: f64,
    pub snapshots: Vec<Snapshot>,
}

impl Recorder {
    pub fn new(balls: usize, top_index: usize, bottom_index: usize) -> Self {
        Recorder {
            top: WallRecorder::new(WallRole::Top, top_index, balls),
            bottom: WallRecorder::new(WallRole::Bottom, bottom_index, balls),
            ball_ball_onsets: 0,
            ball_ball_ke_j: 0.0,
            snapshots: Vec::new(),
        }
    }

    /// Feed one step (see [`WallRecorder::update`]).
    pub fn update(&mut self, w: &StepView, frame: &FrameMotion, in_window: bool) {
        self.top.update(w, frame, in_window);
        self.bottom.update(w, frame, in_window);
        if in_window {
            self.ball_ball_onsets += w.events().ball_ball_onsets as u64;
            self.ball_ball_ke_j += w.events().ball_ball_onset_ke_j;
        }
    }

    /// Keep every ball's position now.
    ///
    /// # Panics
    /// While the world is ahead ([`World::particles`]).
    pub fn snapshot(&mut self, w: &World, phase: f64, chamber_z_m: f64) {
        let p = w.particles();
        self.snapshots.push(Snapshot {
            time_s: w.time_s(),
            phase,
            chamber_z_m,
            x_m: p.pos.iter().map(|v| v.x).collect(),
            y_m: p.pos.iter().map(|v| v.y).collect(),
            z_m: p.pos.iter().map(|v| v.z).collect(),
        });
    }
}
