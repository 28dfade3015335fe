//! Run summary (`summary.json`, its types in [`super::summary_schema`]) and the CSV
//! outputs.

use super::condition::FF_CONVENTION;
use super::error::Error;
use super::impact_histogram::{
    self, as_printed_fixed9, as_printed_sci6, ImpactHistogram, ImpactValues,
};
use super::protocol::ProcessRun;
use super::record::{Impact, WallRecorder};
use super::stats::Quantiles;
use super::substrate::{substrate_map, write_map_csv, ImpactSample, MapError, SubstrateMap};
use super::summary_schema::{
    BallBallOut, ConditionOut, FastImpacts, PlasticOut, RunOut, StagesOut, StressOut,
    SubstrateModelOut, SubstrateOut, Summary, WallOut,
};
use super::vtk::{BallsFrame, ChamberGeometry, DiscBin, DiscCells};
use crate::dem::stress::AreaDefinition;
use crate::io::atomic_write;
use std::collections::BTreeMap;
use std::path::Path;

/// Approach speed above which a contact counts as a "fast impact" (m/s): a tenth of the
/// ~10 m/s peak relative speed of the paper's vibration (reference.md).
pub const IMPACT_MIN_SPEED_M_PER_S: f64 = 1.0;

fn area_index(area: AreaDefinition) -> usize {
    AreaDefinition::ALL
        .iter()
        .position(|a| *a == area)
        .expect("area in ALL")
}

fn window_impacts(rec: &WallRecorder, t0: f64) -> Vec<&Impact> {
    rec.impacts.iter().filter(|i| i.in_window(t0)).collect()
}

fn wall_out(rec: &WallRecorder, t0: f64, window: f64, area: AreaDefinition, top: bool) -> WallOut {
    let imp = window_impacts(rec, t0);
    let n = imp.len();
    let ai = area_index(area);
    let mut by = BTreeMap::new();
    for (k, a) in AreaDefinition::ALL.iter().enumerate() {
        let peaks: Vec<f64> = imp.iter().map(|i| i.peak_stress_pa[k]).collect();
        by.insert(
            a.name().to_string(),
            StressOut {
                stress_peak_mpa: Quantiles::of_sample(&peaks).scaled(1e-6),
                stress_sample_mpa: Quantiles::of_histogram(&rec.samples[k]).scaled(1e-6),
            },
        );
    }
    let peaks: Vec<f64> = imp.iter().map(|i| i.peak_stress_pa[ai]).collect();
    let mut frac = BTreeMap::new();
    for th in [1000.0, 3000.0, 6000.0, 10000.0] {
        let c = peaks.iter().filter(|&&p| p > th * 1e6).count();
        frac.insert(
            format!("{th:.0}"),
            if n > 0 { c as f64 / n as f64 } else { 0.0 },
        );
    }
    let ke_rel = total(imp.iter().map(|i| i.ke_rel_j));
    let ke_lab = total(imp.iter().map(|i| i.ke_lab_j));
    let per_s = n as f64 / window;
    let fast: Vec<&&Impact> = imp
        .iter()
        .filter(|i| i.vn_onset_m_per_s >= IMPACT_MIN_SPEED_M_PER_S)
        .collect();
    let mut fast_by = BTreeMap::new();
    for (k, a) in AreaDefinition::ALL.iter().enumerate() {
        let v: Vec<f64> = fast.iter().map(|i| i.peak_stress_pa[k]).collect();
        fast_by.insert(a.name().to_string(), Quantiles::of_sample(&v).scaled(1e-6));
    }
    let fast_impacts = FastImpacts {
        min_speed_m_per_s: IMPACT_MIN_SPEED_M_PER_S,
        impacts: fast.len(),
        impacts_per_s: fast.len() as f64 / window,
        stress_peak_mpa: fast_by[area.name()],
        ke_at_collision_rel_j_per_s: total(fast.iter().map(|i| i.ke_rel_j)) / window,
        ke_at_collision_lab_j_per_s: total(fast.iter().map(|i| i.ke_lab_j)) / window,
        by_area_definition: fast_by,
    };
    WallOut {
        fast_impacts,
        impacts: n,
        top_impacts_per_s: top.then_some(per_s),
        bottom_impacts_per_s: (!top).then_some(per_s),
        stress_peak_mpa: by[area.name()].stress_peak_mpa,
        stress_sample_mpa: by[area.name()].stress_sample_mpa,
        ke_at_collision_rel_j_per_s: ke_rel / window,
        ke_at_collision_lab_j_per_s: ke_lab / window,
        ke_per_impact_rel_j: if n > 0 { ke_rel / n as f64 } else { 0.0 },
        ke_per_impact_lab_j: if n > 0 { ke_lab / n as f64 } else { 0.0 },
        onset_speed_m_per_s: Quantiles::of_sample(
            &imp.iter().map(|i| i.vn_onset_m_per_s).collect::<Vec<_>>(),
        ),
        peak_force_n: Quantiles::of_sample(&imp.iter().map(|i| i.peak_force_n).collect::<Vec<_>>()),
        contact_duration_s: Quantiles::of_sample(
            &imp.iter().map(|i| i.duration_s).collect::<Vec<_>>(),
        ),
        fraction_peak_above_mpa: frac,
        by_area_definition: by,
        plastic: None,
    }
}

/// What `top.plastic` needs besides the impacts: p_y, the yield speed, the reachable area.
struct PlasticCtx {
    yield_pressure_pa: f64,
    yield_speed_m_per_s: f64,
    reach_area_m2: f64,
}

fn plastic_out(rec: &WallRecorder, t0: f64, window: f64, c: &PlasticCtx) -> PlasticOut {
    let imp = window_impacts(rec, t0);
    let n = imp.len();
    let above = |v: &[&&Impact]| v.iter().filter(|i| i.plastic_work_j > 0.0).count();
    let all: Vec<&&Impact> = imp.iter().collect();
    let fast: Vec<&&Impact> = imp
        .iter()
        .filter(|i| i.vn_onset_m_per_s >= IMPACT_MIN_SPEED_M_PER_S)
        .collect();
    let share = |k: usize, n: usize| if n > 0 { k as f64 / n as f64 } else { 0.0 };
    let q =
        |f: fn(&Impact) -> f64| Quantiles::of_sample(&imp.iter().map(|i| f(i)).collect::<Vec<_>>());
    let work: f64 = imp.iter().fold(0.0, |a, i| a + i.plastic_work_j);
    let n_above = above(&all);
    PlasticOut {
        yield_pressure_mpa: c.yield_pressure_pa * 1e-6,
        yield_speed_m_per_s: c.yield_speed_m_per_s,
        impacts_above_yield: n_above,
        fraction_above_yield: share(n_above, n),
        fast_fraction_above_yield: share(above(&fast), fast.len()),
        peak_mean_pressure_mpa: q(|i| i.peak_mean_pressure_pa).scaled(1e-6),
        plastic_work_j: q(|i| i.plastic_work_j),
        plastic_depth_um: q(|i| i.plastic_depth_m).scaled(1e6),
        plastic_work_j_per_s: work / window,
        plastic_work_density_j_per_m2_s: work / window / c.reach_area_m2,
    }
}

impl ProcessRun {
    /// Statistics window start (s).
    pub fn window_start_s(&self) -> f64 {
        self.phase.window_start_s(&self.protocol)
    }

    /// The substrate map of the top wall's impacts in the statistics window, over the disc
    /// the contact points can reach; the summary turns a refusal into a warning.
    pub fn substrate_map(&self) -> Result<SubstrateMap, MapError> {
        self.substrate_map_since(self.window_start_s(), self.protocol.window_s)
    }

    /// The map of the impacts from `t0` on, over `window_s`.
    fn substrate_map_since(&self, t0: f64, window_s: f64) -> Result<SubstrateMap, MapError> {
        let r_reach = self.condition.chamber.radius_m - 0.5 * self.condition.diameter_m;
        let plastic = self.world.substrate_law().model().yields();
        let samples: Vec<ImpactSample> = window_impacts(&self.recorder.top, t0)
            .iter()
            .map(|i| ImpactSample {
                x_m: i.x_m,
                y_m: i.y_m,
                onset_s: i.onset_s,
                vn_onset_m_per_s: i.vn_onset_m_per_s,
                peak_stress_pa: i.peak_stress_pa[area_index(self.protocol.area)],
                ke_rel_j: i.ke_rel_j,
                contact_radius_m: i.contact_radius_m,
                plastic_work_j: plastic.then_some(i.plastic_work_j),
            })
            .collect();
        substrate_map(
            &samples,
            r_reach,
            window_s,
            IMPACT_MIN_SPEED_M_PER_S,
            &self.protocol.map,
        )
    }

    /// One VTK frame of the current state: the balls, the chamber at its lab position and
    /// the substrate map of the impacts since the vibration started at `start_s`.
    pub(super) fn write_vtk_frame(&mut self, start_s: f64) -> Result<(), Error> {
        let t = self.world.time_s();
        let disc = (t > start_s)
            .then(|| self.substrate_map_since(start_s, t - start_s).ok())
            .flatten()
            .map(|m| {
                let mut d = DiscCells::new(
                    m.bins
                        .iter()
                        .map(|b| DiscBin {
                            r_inner_m: b.r_inner_m,
                            r_outer_m: b.r_outer_m,
                            theta_lo_rad: b.theta_lo_rad,
                            theta_hi_rad: b.theta_hi_rad,
                        })
                        .collect(),
                );
                let col = |f: fn(&super::substrate::MapBin) -> f64| m.bins.iter().map(f).collect();
                d.push_values("impacts_per_s", col(|b| b.impacts_per_s));
                d.push_values("fast_impacts_per_s", col(|b| b.fast_impacts_per_s));
                d.push_values("stress_peak_mean_mpa", col(|b| b.stress_peak_mean_mpa));
                d.push_values("stress_peak_max_mpa", col(|b| b.stress_peak_max_mpa));
                d.push_values("energy_j_per_m2_per_s", col(|b| b.energy_j_per_m2_per_s));
                if m.bins
                    .iter()
                    .all(|b| b.plastic_work_j_per_m2_per_s.is_some())
                {
                    d.push_values(
                        "plastic_work_j_per_m2_per_s",
                        col(|b| b.plastic_work_j_per_m2_per_s.unwrap_or(0.0)),
                    );
                }
                d
            });
        let frame = self.world.config().frame;
        let p = self.world.particles();
        let balls = BallsFrame {
            time_s: t,
            step: self.world.step_count(),
            chamber_z_m: frame.displacement(t),
            chamber_vz_m_per_s: frame.velocity(t),
            pos_m: bytemuck::cast_slice(&p.pos),
            radius_m: &p.radius,
            vel_m_per_s: bytemuck::cast_slice(&p.vel),
            omega_rad_per_s: bytemuck::cast_slice(&p.omega),
            force_n: bytemuck::cast_slice(&p.force),
        };
        let chamber = ChamberGeometry {
            radius_m: self.condition.chamber.radius_m,
            height_m: self.condition.chamber.height_m,
        };
        let Some(v) = self.vtk.as_mut() else {
            return Ok(());
        };
        v.series
            .write_frame(&balls, &chamber, disc.as_ref())
            .map(|_| ())
            .map_err(|err| Error::Vtk { time_s: t, err })
    }

    pub fn summary(&self) -> Summary {
        self.summary_with(self.substrate_map())
    }

    fn summary_with(&self, map: Result<SubstrateMap, MapError>) -> Summary {
        let c = &self.condition;
        let pr = &self.protocol;
        let t0 = self.window_start_s();
        let w = pr.window_s;
        let steps = self.world.step_count();
        let mut warnings = self.warnings.clone();
        let top_ended = window_impacts(&self.recorder.top, t0).len();
        if top_ended == 0 && self.recorder.top.samples[0].n > 0 {
            warnings.push(
                "no top impact ended in the statistics window while balls stayed pressed against the top: \
                 the bed is jammed (wedged against the walls; see snapshots.csv) or the window is too short"
                    .to_string(),
            );
        }
        let r = c.chamber.radius_m;
        let substrate = match map {
            Ok(m) => Some(SubstrateOut {
                map: m.summary,
                chamber_radius_m: r,
                rim_share_never_hit: 1.0 - ((r - 0.5 * c.diameter_m) / r).powi(2),
            }),
            Err(e) => {
                warnings.push(format!("no substrate map: {e}"));
                None
            }
        };
        Summary {
            condition: ConditionOut {
                d_mm: c.diameter_m * 1e3,
                balls: c.balls,
                mass_g: c.mass_kg * 1e3,
                ff: c.ff,
                ff_convention: FF_CONVENTION.to_string(),
                amplitude_m: c.vibration.amplitude_m,
                frequency_hz: c.vibration.frequency_hz,
                chamber_radius_m: c.chamber.radius_m,
                chamber_height_m: c.chamber.height_m,
                law: pr.law.kind,
                tensile: pr.law.tensile,
                damping: pr.law.damping,
                area_definition: pr.area,
                restitution: c.material.restitution,
                friction: c.material.friction,
                substrate: pr.substrate.map(|s| {
                    let law = self.world.substrate_law();
                    SubstrateModelOut {
                        material: s.kind,
                        law: law.kind,
                        young_pa: s.material.young_pa,
                        poisson: s.material.poisson,
                        yield_stress_pa: s.material.yield_stress_pa,
                        yield_pressure_pa: s.yield_pressure_pa,
                        e_star_pa: law.e_star_pa,
                    }
                }),
            },
            run: RunOut {
                dt_s: self.world.config().dt_s,
                steps,
                steps_per_contact: pr.steps_per_contact,
                simulated_s: self.world.time_s(),
                settle_s: self.settle_end_s,
                settle_dt_s: pr.settle_steps_per_contact.map(|_| self.settle_dt_s),
                vibration_s: pr.vibration_s,
                window_s: w,
                wall_time_s: self.wall_time_s,
                particle_steps_per_s: if self.wall_time_s > 0.0 {
                    steps as f64 * c.balls as f64 / self.wall_time_s
                } else {
                    0.0
                },
                threads: rayon::current_num_threads(),
                seed: pr.seed,
                version: env!("CARGO_PKG_VERSION").to_string(),
                warnings,
                stage_wall_s: Some({
                    let (settle, vibration) = self.stage_times();
                    StagesOut {
                        settle,
                        vibration,
                        record_s: self.record_s,
                    }
                }),
            },
            top: WallOut {
                plastic: self
                    .plastic_ctx()
                    .map(|ctx| plastic_out(&self.recorder.top, t0, w, &ctx)),
                ..wall_out(&self.recorder.top, t0, w, pr.area, true)
            },
            bottom: wall_out(&self.recorder.bottom, t0, w, pr.area, false),
            ball_ball: BallBallOut {
                impacts_per_s: self.recorder.ball_ball_onsets as f64 / w,
                ke_at_collision_j_per_s: self.recorder.ball_ball_ke_j / w,
            },
            substrate,
        }
    }

    /// The yielding substrate's constants for `top.plastic` (`None`: elastic).
    fn plastic_ctx(&self) -> Option<PlasticCtx> {
        let law = self.world.substrate_law();
        if !law.model().yields() {
            return None;
        }
        let c = &self.condition;
        let r = 0.5 * c.diameter_m;
        let pair = crate::dem::law::thornton::ThorntonPair::of(law, r);
        let reach = c.chamber.radius_m - r;
        Some(PlasticCtx {
            yield_pressure_pa: law.yield_pressure_pa,
            yield_speed_m_per_s: pair.yield_speed(self.world.particles().mass[0]),
            reach_area_m2: std::f64::consts::PI * reach * reach,
        })
    }

    /// Write summary.json and the CSVs into `dir`, each atomically.
    pub fn write_outputs(&self, dir: &Path) -> std::io::Result<Summary> {
        let map = self.substrate_map();
        if let Ok(m) = &map {
            write_map_csv(m, &dir.join("substrate_map.csv"))?;
        }
        let s = self.summary_with(map);
        for (name, rec) in [
            ("top", &self.recorder.top),
            ("bottom", &self.recorder.bottom),
        ] {
            let plastic = name == "top" && self.plastic_ctx().is_some();
            atomic_write(
                &dir.join(format!("impacts_{name}.csv")),
                &impacts_csv(rec, plastic)?,
            )?;
            atomic_write(
                &dir.join(format!("histogram_{name}.csv")),
                &samples_csv(rec)?,
            )?;
        }
        let table = self.recorder.top.impacts.iter().map(|i| ImpactValues {
            onset_s: as_printed_fixed9(i.onset_s),
            values: [
                i.peak_stress_pa[0] * 1e-6,
                i.peak_stress_pa[1] * 1e-6,
                i.peak_stress_pa[2] * 1e-6,
                i.ke_rel_j,
                i.ke_lab_j,
            ]
            .map(as_printed_sci6),
        });
        let r = &s.run;
        let hist =
            ImpactHistogram::of_impacts(table, r.settle_s + r.vibration_s - r.window_s, r.window_s);
        atomic_write(
            &dir.join(impact_histogram::FILE),
            &hist.to_csv().map_err(io_err)?,
        )?;
        atomic_write(
            &dir.join("snapshots.csv"),
            &snapshots_csv(&self.recorder.snapshots)?,
        )?;
        crate::io::write_json(&dir.join("summary.json"), &s)?;
        Ok(s)
    }
}

fn io_err(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// A CSV writer into memory with `header` written.
fn csv_writer(header: &[&str]) -> std::io::Result<csv::Writer<Vec<u8>>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(io_err)?;
    Ok(w)
}

fn csv_bytes(w: csv::Writer<Vec<u8>>) -> std::io::Result<Vec<u8>> {
    w.into_inner().map_err(io_err)
}

/// `impacts_<wall>.csv`: every recorded impact of one wall; with `plastic` (a yielding
/// substrate) three more columns: the largest mean contact pressure, the dent, the work.
fn impacts_csv(rec: &WallRecorder, plastic: bool) -> std::io::Result<Vec<u8>> {
    let mut header = vec![
        "ball",
        "onset_s",
        "vn_onset_m_per_s",
        "ke_rel_j",
        "ke_lab_j",
        "peak_force_n",
        "peak_stress_hertz_overlap_mpa",
        "peak_stress_geometric_cap_mpa",
        "peak_stress_force_hertz_mpa",
        "duration_s",
        "x_m",
        "y_m",
        "contact_radius_m",
    ];
    if plastic {
        header.extend([
            "peak_mean_pressure_mpa",
            "plastic_depth_m",
            "plastic_work_j",
        ]);
    }
    let mut w = csv_writer(&header)?;
    for i in &rec.impacts {
        let mut row = vec![
            i.ball.to_string(),
            format!("{:.9}", i.onset_s),
            format!("{:.6}", i.vn_onset_m_per_s),
            format!("{:.6e}", i.ke_rel_j),
            format!("{:.6e}", i.ke_lab_j),
            format!("{:.6e}", i.peak_force_n),
            format!("{:.6e}", i.peak_stress_pa[0] * 1e-6),
            format!("{:.6e}", i.peak_stress_pa[1] * 1e-6),
            format!("{:.6e}", i.peak_stress_pa[2] * 1e-6),
            format!("{:.6e}", i.duration_s),
            format!("{:.6e}", i.x_m),
            format!("{:.6e}", i.y_m),
            format!("{:.6e}", i.contact_radius_m),
        ];
        if plastic {
            row.extend([
                format!("{:.6e}", i.peak_mean_pressure_pa * 1e-6),
                format!("{:.6e}", i.plastic_depth_m),
                format!("{:.6e}", i.plastic_work_j),
            ]);
        }
        w.write_record(row).map_err(io_err)?;
    }
    csv_bytes(w)
}

/// `histogram_<wall>.csv`: per-step stress samples in the window per area definition,
/// the non-empty bins.
fn samples_csv(rec: &WallRecorder) -> std::io::Result<Vec<u8>> {
    let mut header = vec!["bin_lo_mpa".to_string(), "bin_hi_mpa".to_string()];
    header.extend(
        AreaDefinition::ALL
            .iter()
            .map(|a| format!("samples_{}", a.name())),
    );
    let mut w = csv_writer(&header.iter().map(String::as_str).collect::<Vec<_>>())?;
    let h0 = &rec.samples[0];
    for k in 0..h0.counts.len() {
        if rec.samples.iter().all(|x| x.counts[k] == 0) {
            continue;
        }
        let mut row = vec![
            format!("{:.6e}", h0.edge(k) * 1e-6),
            format!("{:.6e}", h0.edge(k + 1) * 1e-6),
        ];
        row.extend(rec.samples.iter().map(|x| x.counts[k].to_string()));
        w.write_record(&row).map_err(io_err)?;
    }
    csv_bytes(w)
}

/// The columns of `snapshots.csv`.
pub const SNAPSHOT_COLUMNS: [&str; 7] = [
    "time_s",
    "phase",
    "chamber_z_m",
    "ball",
    "x_m",
    "y_m",
    "z_m",
];

/// `snapshots.csv`: the balls at the snapshot phases of the last cycle.
fn snapshots_csv(snaps: &[super::record::Snapshot]) -> std::io::Result<Vec<u8>> {
    let mut w = csv_writer(&SNAPSHOT_COLUMNS)?;
    for sn in snaps {
        for b in 0..sn.x_m.len() {
            w.write_record([
                format!("{:.6}", sn.time_s),
                format!("{:.4}", sn.phase),
                format!("{:.6e}", sn.chamber_z_m),
                b.to_string(),
                format!("{:.6e}", sn.x_m[b]),
                format!("{:.6e}", sn.y_m[b]),
                format!("{:.6e}", sn.z_m[b]),
            ])
            .map_err(io_err)?;
        }
    }
    csv_bytes(w)
}
/// A sum that is +0.0 when empty (`Iterator::sum` of f64 starts from -0.0, which would
/// print as "-0.00 J/s" for a wall without impacts); the same bits otherwise.
fn total(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |a, b| a + b)
}
