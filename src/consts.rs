//! Physical constants and shipped defaults, each with its source.
//!
//! Everything inside `bic` is SI (m, kg, s, N, Pa). Paper = Numerical simulation of the
//! ball impact process (`shared/seed-ball-impact-paper.txt`), section 2.1 and Table 2.

/// Standard gravity, m/s^2 (CGPM 1901).
pub const GRAVITY_M_PER_S2: f64 = 9.80665;

/// ZrO2 Young's modulus, Pa (paper, section 2.1).
pub const ZRO2_YOUNG_PA: f64 = 2.1e11;
/// ZrO2 Poisson's ratio (paper, section 2.1).
pub const ZRO2_POISSON: f64 = 0.31;
/// ZrO2 ball density, kg/m^3. Not stated in the paper; derived from its mass/count pairs
/// (50 g <-> 15,921 balls of 1 mm gives 5,998 kg/m^3; 25 g <-> 64 balls of 5 mm gives
/// 5,968 kg/m^3), and the usual value for yttria-stabilised zirconia (6.0 g/cm^3).
pub const ZRO2_DENSITY_KG_PER_M3: f64 = 6000.0;
/// Restitution coefficient ball–ball and ball–wall (paper, section 2.1).
pub const ZRO2_RESTITUTION: f64 = 0.5;
/// Coulomb friction coefficient ball–ball and ball–wall (paper, section 2.1).
pub const ZRO2_FRICTION: f64 = 0.6;

/// Titanium substrates (the top inner surface in the paper's application: HAp on Ti).
/// CP titanium Grade 2 (ASTM B348 / F67): E = 105 GPa, nu = 0.37, density 4,510 kg/m^3,
/// yield stress 275 MPa, the standard's minimum 0.2 % proof stress (ASM Handbook vol. 2,
/// "Properties of wrought titanium"; MatWeb "Titanium, Grade 2").
pub const TI_CP2_YOUNG_PA: f64 = 1.05e11;
pub const TI_CP2_POISSON: f64 = 0.37;
pub const TI_CP2_DENSITY_KG_PER_M3: f64 = 4510.0;
pub const TI_CP2_YIELD_PA: f64 = 2.75e8;
/// Ti-6Al-4V, annealed (ASTM B348 Grade 5 / F136): E = 113.8 GPa, nu = 0.342, density
/// 4,430 kg/m^3, yield stress 880 MPa (typical annealed bar; F136's minimum is 795 MPa)
/// (ASM Handbook vol. 2; MatWeb "Titanium Ti-6Al-4V (Grade 5), Annealed").
pub const TI6AL4V_YOUNG_PA: f64 = 1.138e11;
pub const TI6AL4V_POISSON: f64 = 0.342;
pub const TI6AL4V_DENSITY_KG_PER_M3: f64 = 4430.0;
pub const TI6AL4V_YIELD_PA: f64 = 8.8e8;
/// Thornton's limiting contact pressure p_y over the yield stress Y: Tabor's (1951) mean
/// pressure of a fully plastic indentation, p_m = 2.8 Y (the hardness). In Thornton's
/// model the mean pressure tends to p_y as the contact grows, and the process's impacts
/// arrive far above the yield speed (v / v_y ~ 20–100 at 1–5 m/s), where the plastic
/// loading line carries the force: p_y is then the pressure the substrate actually
/// sustains. The alternative, first yield of a Hertz contact (p0 = 1.60 Y, von Mises,
/// nu = 0.3; Johnson 1985, section 6.2), makes the substrate softer than its hardness
/// (restitution 0.40 instead of 0.56 for 5 mm ZrO2 on CP Ti at 1 m/s); give
/// `--yield-pressure-mpa` for it or for a measured hardness.
pub const YIELD_PRESSURE_OVER_YIELD_STRESS: f64 = 2.8;

/// Chamber inner radius, m (paper, section 2.2: 40 mm diameter).
pub const CHAMBER_RADIUS_M: f64 = 0.020;
/// Chamber inner height, m (paper, section 2.2: 40 mm).
pub const CHAMBER_HEIGHT_M: f64 = 0.040;
/// Vibration amplitude, m (paper, section 2.3: 40 mm, fixed).
pub const VIBRATION_AMPLITUDE_M: f64 = 0.040;
/// Vibration frequency, Hz (paper, section 2.3: 20 Hz, fixed).
pub const VIBRATION_FREQUENCY_HZ: f64 = 20.0;

/// Reference volume of the filling-fraction convention, m^3.
///
/// The paper pairs ff = 19 % with 50 g of balls for every diameter (section 2.3), so
/// ff = mass / (rho * V_ref) with V_ref = 50 g / (0.19 * 6000 kg/m^3) = 43.86 cm^3. This
/// reproduces the paper's 15,921 balls of 1 mm within 0.04 % and its 125 balls of 5 mm
/// within 2 % (127); the cylinder itself is 50.27 cm^3 (reference.md, "Filling fraction").
pub const FF_REFERENCE_VOLUME_M3: f64 = 0.050 / (0.19 * ZRO2_DENSITY_KG_PER_M3);

/// Smallest free height above the resting bed, as a fraction of the chamber height, for a
/// condition to count as one whose balls can still move (`process::feasibility`): the
/// free height H - h_bed must be >= max(d/2, MIN_FREE_HEIGHT_FRACTION * H), h_bed being the
/// bed at random packing. The paper's own densest bed (5 mm, 307 balls, ff 44 %) leaves
/// 13.3 mm (0.33 H) at a bulk solid fraction of 0.60 (12.8 mm at the wall-corrected
/// 0.587 that the check uses), and its single 25 mm ball 15 mm (0.375 H); below 0.25 H
/// nothing has been simulated or validated, and the balls no longer fly as a group.
pub const MIN_FREE_HEIGHT_FRACTION: f64 = 0.25;

/// The free-fall fill model of `process::feasibility::fill`: bic's settled fill (balls
/// dropped from a jittered grid, friction on, settled by the kinetic-energy criterion)
/// stands h_fill = FILL_BULK_FACTOR h_rcp + FILL_TOP_PER_D d above the floor when it has
/// more than one layer, h_rcp being the random-close-packing bed of the room check. A
/// least-squares fit to the median settled top of 41 multi-layer conditions (3-20 mm,
/// 148 fills, seeds 1-6; `bench/fill/run.sh`, data/dem/fill/fills.csv): the frictional
/// fill packs looser than random close packing (bulk ~0.5 against Dixon's ~0.59) and its
/// top ball stands about half a diameter above the mean surface.
pub const FILL_BULK_FACTOR: f64 = 1.183;
/// See [`FILL_BULK_FACTOR`].
pub const FILL_TOP_PER_D: f64 = 0.478;
/// RMS error of that fit (m): the estimated fill must stay this far under the lid. Every
/// probed condition this refuses jammed above the lid in at least a third of its seeds
/// (but 1,800 x 3 mm, 0 of 2, which the room check refuses too); of those it passes only
/// 9 x 15 mm jammed, in 1 of 6 seeds.
pub const FILL_CLEARANCE_M: f64 = 1.77e-3;

/// ISO 13779-2 minimum tensile adhesion of HAp coatings on implants, Pa.
pub const ISO_13779_ADHESION_PA: f64 = 15.0e6;
