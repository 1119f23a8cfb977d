//! The `[stand]`, `[cup]` and `[needle]` tables: the stand's geometry, its
//! as-built errors and compliance, the cups and the needle.

use super::*;

/// `[stand.cup]`: the cone-bottomed cups (both cups alike).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CupFile {
    /// Cone half-angle from the axis, degrees (default 45).
    pub half_angle_deg: f64,
    /// Rim radius, m (default 0.008).
    pub rim_radius_m: f64,
    /// Coulomb friction coefficient between needle and cup while the ball
    /// slides (default 0.15).
    pub friction: f64,
    /// The coefficient while the ball sticks, at least `friction` (default:
    /// `friction`; see [`CupFile::static_friction`]).
    pub static_friction: Option<f64>,
    /// A ball whose surface slips over the cup slower than this sticks
    /// (static friction holds it), m/s (default 1e-4: a seating ball slides
    /// down the wall at millimetres a second, one at the edge of its
    /// friction band creeps at micrometres a second). Used only where
    /// `static_friction` exceeds `friction`.
    pub stick_speed_m_per_s: f64,
    /// Facets around the cone, each tangent to the true cone along its
    /// centre line (default 24). With [`CupContact::Cone`] they only find
    /// the needle ball's contacts; with [`CupContact::Facets`] the ball
    /// rests on them (`examples/cone_facets.rs`).
    pub segments: usize,
    /// What the needle ball touches: the true cone (default) or the facets.
    pub contact: CupContact,
}

/// `stand.cup.contact`: the surface a needle ball meets in a cup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CupContact {
    /// The true cone: the ball's contacts are the cone's tangent planes
    /// at the facets' azimuths turned about the cup axis so that the ball
    /// sits on a facet's centre line, where the facet touches the cone (the
    /// exact cone contact under the ball; every fourth facet's plane beside
    /// it), made in the narrow phase, so the ball rests where it would in a
    /// smooth cone for any facet count.
    #[default]
    Cone,
    /// The facets themselves, a polygonal cup (the reference of
    /// `examples/cone_facets.rs`).
    Facets,
}

impl CupFile {
    /// The friction coefficient while the ball sticks (its surface slips
    /// over the cup slower than `stick_speed_m_per_s`): `static_friction`,
    /// or `friction` where not given (Coulomb's law with one coefficient).
    pub fn static_friction(&self) -> f64 {
        self.static_friction.unwrap_or(self.friction)
    }
}

impl Default for CupFile {
    fn default() -> Self {
        CupFile {
            half_angle_deg: 45.0,
            rim_radius_m: 0.008,
            friction: 0.15,
            static_friction: None,
            stick_speed_m_per_s: 1e-4,
            segments: 24,
            contact: CupContact::Cone,
        }
    }
}

/// `[stand]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandFile {
    /// True pose of the stand frame S in the world.
    pub world_from_stand: ScenePose,
    /// As-built offsets (docs/model.md section 3.2; default 0).
    #[serde(default)]
    pub slide_cup_m: [f64; 3],
    /// Rod pivot offset, m (default 0).
    #[serde(default)]
    pub rod_pivot_m: [f64; 3],
    /// Rod cup rise, m (default 0).
    #[serde(default)]
    pub rod_cup_rise_m: f64,
    /// Rail travel `[min, max]` of `slide_m`, m.
    pub rail_travel_m: [f64; 2],
    /// Rod length range, m.
    pub rod_length_range_m: [f64; 2],
    /// Rod angle range, rad (or `rod_angle_range_deg`; default ±180°).
    pub rod_angle_range_rad: Option<[f64; 2]>,
    /// Rod angle range, degrees.
    pub rod_angle_range_deg: Option<[f64; 2]>,
    /// The cups.
    #[serde(default)]
    pub cup: CupFile,
    /// How the built stand differs from this nominal geometry (default: not at all).
    #[serde(default)]
    pub as_built: StandAsBuiltFile,
}

/// `[stand.as_built]`: the stand as built. The readings carry the nominal
/// geometry above; the physics builds this one, and its sensors read
/// through these errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StandAsBuiltFile {
    /// True slide-cup offset, m (default: the nominal `slide_cup_m`).
    pub slide_cup_m: Option<[f64; 3]>,
    /// True rod pivot offset, m (default: the nominal `rod_pivot_m`).
    pub rod_pivot_m: Option<[f64; 3]>,
    /// True rod cup rise, m (default: the nominal `rod_cup_rise_m`).
    pub rod_cup_rise_m: Option<f64>,
    /// The rod is this much longer than its displacement sensor reads, m (default 0).
    pub rod_length_zero_m: f64,
    /// Angle of the laser beam against the rail, rad: the laser reads
    /// `slide · cos(angle)` (default 0).
    pub laser_cosine_error_rad: f64,
    /// Tilt of the pivot axis from the stand's z, rad: `[about x, about y]`,
    /// applied as `Ry(y)·Rx(x)` (default 0). The rod and its cup turn in the
    /// tilted plane; the readings assume a vertical pivot.
    pub pivot_tilt_rad: [f64; 2],
    /// The rail's straightness error: a parabolic bow, the table's deviation
    /// from the straight line between the travel ends at mid-travel, m,
    /// `[lateral (+y), vertical (+z)]`; the table turns with the rail's
    /// slope (default 0: straight). The readings assume a straight rail.
    pub rail_bow_m: [f64; 2],
    /// The telescopic rod as a tube that bends under the press (default:
    /// rigid). Exclusive with `rod_bending_stiffness_n_m2`.
    pub rod: Option<RodSectionFile>,
    /// The rod's bending stiffness EI in both planes, N·m², weightless
    /// (default: rigid). Exclusive with `rod`.
    pub rod_bending_stiffness_n_m2: Option<f64>,
    /// The pivot bearing's tilt stiffness about the axes across the pivot
    /// axis, N·m/rad (default: rigid).
    pub pivot_tilt_stiffness_n_m_per_rad: Option<f64>,
    /// The table's tilt stiffness on its carriage about the axes across the
    /// stand's z, N·m/rad (default: rigid).
    pub table_tilt_stiffness_n_m_per_rad: Option<f64>,
}

/// `[stand.as_built] rod = { … }`: the telescopic rod as a round tube.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RodSectionFile {
    /// Young's modulus, Pa (aluminium 69e9, steel 200e9).
    pub young_modulus_pa: f64,
    /// Outer diameter, m.
    pub outer_diameter_m: f64,
    /// Wall thickness, m (at most half the outer diameter: a solid bar).
    pub wall_m: f64,
    /// Density, kg/m³ (aluminium 2700); 0 is weightless (default 0).
    #[serde(default)]
    pub density_kg_per_m3: f64,
}

/// Standard gravity, m/s² (the twin's, and the rod's own weight in the budget).
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Poisson's ratio assumed for the rod's torsion (aluminium and steel are 0.3-0.33).
pub const ROD_POISSON_RATIO: f64 = 0.33;

/// The rod's section and material as its stiffness and mass.
pub(super) fn rod_from_section(section: &RodSectionFile) -> RodCompliance {
    let outer = section.outer_diameter_m;
    let inner = (outer - 2.0 * section.wall_m).max(0.0);
    let second_moment_m4 = std::f64::consts::PI / 64.0 * (outer.powi(4) - inner.powi(4));
    let area_m2 = std::f64::consts::PI / 4.0 * (outer * outer - inner * inner);
    let bending_n_m2 = section.young_modulus_pa * second_moment_m4;
    RodCompliance {
        bending_n_m2,
        torsion_n_m2: bending_n_m2 / (1.0 + ROD_POISSON_RATIO),
        mass_per_length_kg_per_m: section.density_kg_per_m3 * area_m2,
    }
}

/// `[needle]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeedleFile {
    /// Radius of the ball at the needle tip, m (default 0.0015).
    pub tip_radius_m: f64,
}

impl Default for NeedleFile {
    fn default() -> Self {
        NeedleFile { tip_radius_m: 1.5e-3 }
    }
}

/// The stand of a validated scene.
pub(super) struct ValidStand {
    pub(super) geometry: StandGeometry,
    pub(super) as_built: StandGeometry,
    pub(super) compliance: StandCompliance,
    pub(super) world_from_stand: Pose,
    pub(super) rod_angle_range_rad: [f64; 2],
    pub(super) rail_travel_m: [f64; 2],
    pub(super) rod_length_range_m: [f64; 2],
    pub(super) cup: CupFile,
}

/// `stand.as_built.rod` or `stand.as_built.rod_bending_stiffness_n_m2` (not
/// both), each number in its stated range.
pub(super) fn validate_rod_compliance(at: &Located, built: &StandAsBuiltFile) -> Result<Option<RodCompliance>> {
    match (&built.rod, built.rod_bending_stiffness_n_m2) {
        (Some(_), Some(_)) => Err(at.err(
            "stand.as_built.rod_bending_stiffness_n_m2",
            "give either stand.as_built.rod (the tube's section and material) or its EI, not both",
        )),
        (None, None) => Ok(None),
        (None, Some(bending)) => {
            at.within("stand.as_built.rod_bending_stiffness_n_m2", bending, 1.0, 1e7, " N·m²")?;
            Ok(Some(RodCompliance {
                bending_n_m2: bending,
                torsion_n_m2: bending / (1.0 + ROD_POISSON_RATIO),
                mass_per_length_kg_per_m: 0.0,
            }))
        }
        (Some(rod), None) => {
            at.within(
                "stand.as_built.rod.young_modulus_pa",
                rod.young_modulus_pa,
                1e8,
                1e12,
                " Pa",
            )?;
            at.within(
                "stand.as_built.rod.outer_diameter_m",
                rod.outer_diameter_m,
                1e-3,
                0.5,
                " m",
            )?;
            at.within(
                "stand.as_built.rod.wall_m",
                rod.wall_m,
                1e-4,
                rod.outer_diameter_m / 2.0,
                " m (at most half the outer diameter)",
            )?;
            at.within(
                "stand.as_built.rod.density_kg_per_m3",
                rod.density_kg_per_m3,
                0.0,
                3e4,
                " kg/m³",
            )?;
            let compliance = rod_from_section(rod);
            at.within(
                "stand.as_built.rod (its EI)",
                compliance.bending_n_m2,
                1.0,
                1e7,
                " N·m²",
            )?;
            Ok(Some(compliance))
        }
    }
}

/// The stand offsets under `prefix` are within ±[`MAX_OFFSET_M`].
pub(super) fn check_offsets(at: &Located, prefix: &str, geometry: &StandGeometry) -> Result<()> {
    at.all_within(
        &format!("{prefix}.slide_cup_m"),
        &geometry.slide_cup_m,
        MAX_OFFSET_M,
        " m",
    )?;
    at.all_within(
        &format!("{prefix}.rod_pivot_m"),
        &geometry.rod_pivot_m,
        MAX_OFFSET_M,
        " m",
    )?;
    at.within(
        &format!("{prefix}.rod_cup_rise_m"),
        geometry.rod_cup_rise_m,
        -MAX_OFFSET_M,
        MAX_OFFSET_M,
        " m",
    )
}

pub(super) fn validate_stand(at: &Located, stand: &StandFile) -> Result<ValidStand> {
    let world_from_stand = at.pose("stand.world_from_stand", &stand.world_from_stand)?;
    let geometry = StandGeometry {
        slide_cup_m: stand.slide_cup_m,
        rod_pivot_m: stand.rod_pivot_m,
        rod_cup_rise_m: stand.rod_cup_rise_m,
    };
    check_offsets(at, "stand", &geometry)?;
    at.range("stand.rail_travel_m", stand.rail_travel_m, MAX_DISTANCE_M, " m")?;
    at.range("stand.rod_length_range_m", stand.rod_length_range_m, 100.0, " m")?;
    if stand.rod_length_range_m[0] <= 0.0 {
        return Err(at.err("stand.rod_length_range_m", "the shortest rod must be longer than 0"));
    }
    let rod_angle_range_rad = rod_angle_range(at, stand)?;
    let cup = stand.cup;
    check_cup(at, &cup)?;
    let as_built = validate_as_built(at, stand)?;
    let compliance = validate_compliance(at, &stand.as_built)?;
    Ok(ValidStand {
        geometry,
        as_built,
        compliance,
        world_from_stand,
        rod_angle_range_rad,
        rail_travel_m: stand.rail_travel_m,
        rod_length_range_m: stand.rod_length_range_m,
        cup,
    })
}

/// `stand.rod_angle_range_rad` (or `_deg`), rad: the whole turn when neither is given.
fn rod_angle_range(at: &Located, stand: &StandFile) -> Result<[f64; 2]> {
    let rod_angle_range_rad = match (stand.rod_angle_range_rad, stand.rod_angle_range_deg) {
        (Some(_), Some(_)) => return Err(at.err("stand.rod_angle_range_rad", "give _rad or _deg, not both")),
        (Some(rad), None) => rad,
        (None, Some(deg)) => deg.map(f64::to_radians),
        (None, None) => [-std::f64::consts::PI, std::f64::consts::PI],
    };
    at.range(
        "stand.rod_angle_range_rad",
        rod_angle_range_rad,
        MAX_ROD_ANGLE_RAD,
        " rad",
    )?;
    Ok(rod_angle_range_rad)
}

/// `[stand.cup]`: its half angle, rim, friction and facets in their ranges.
fn check_cup(at: &Located, cup: &CupFile) -> Result<()> {
    if !(cup.half_angle_deg > 5.0 && cup.half_angle_deg < 85.0) {
        return Err(at.err(
            "stand.cup.half_angle_deg",
            format!("{} must be between 5 and 85 degrees", cup.half_angle_deg),
        ));
    }
    at.positive_up_to("stand.cup.rim_radius_m", cup.rim_radius_m, 0.1, " m")?;
    at.within("stand.cup.friction", cup.friction, 0.0, 2.0, "")?;
    at.positive_up_to("stand.cup.stick_speed_m_per_s", cup.stick_speed_m_per_s, 0.01, " m/s")?;
    if let Some(stick) = cup.static_friction {
        at.within("stand.cup.static_friction", stick, 0.0, 2.0, "")?;
        if stick < cup.friction {
            return Err(at.err(
                "stand.cup.static_friction",
                format!(
                    "{stick} is below stand.cup.friction {} (the friction while the ball slides): static \
                     friction is at least the kinetic one",
                    cup.friction
                ),
            ));
        }
    }
    at.count("stand.cup.segments", cup.segments, 8, MAX_CUP_SEGMENTS)?;
    Ok(())
}

/// `[stand.as_built]`'s geometry (each offset the nominal one where not
/// given) and its other errors in their bounds.
fn validate_as_built(at: &Located, stand: &StandFile) -> Result<StandGeometry> {
    let built = &stand.as_built;
    let as_built = StandGeometry {
        slide_cup_m: built.slide_cup_m.unwrap_or(stand.slide_cup_m),
        rod_pivot_m: built.rod_pivot_m.unwrap_or(stand.rod_pivot_m),
        rod_cup_rise_m: built.rod_cup_rise_m.unwrap_or(stand.rod_cup_rise_m),
    };
    check_offsets(at, "stand.as_built", &as_built)?;
    at.within(
        "stand.as_built.rod_length_zero_m",
        built.rod_length_zero_m,
        -MAX_AS_BUILT_ERROR,
        MAX_AS_BUILT_ERROR,
        " m",
    )?;
    at.within(
        "stand.as_built.laser_cosine_error_rad",
        built.laser_cosine_error_rad,
        0.0,
        MAX_AS_BUILT_ERROR,
        " rad",
    )?;
    for (axis, tilt) in ["x", "y"].iter().zip(built.pivot_tilt_rad) {
        at.within(
            &format!("stand.as_built.pivot_tilt_rad (about {axis})"),
            tilt,
            -MAX_AS_BUILT_ERROR,
            MAX_AS_BUILT_ERROR,
            " rad",
        )?;
    }
    for (direction, bow) in ["lateral", "vertical"].iter().zip(built.rail_bow_m) {
        at.within(
            &format!("stand.as_built.rail_bow_m ({direction})"),
            bow,
            -MAX_RAIL_BOW_M,
            MAX_RAIL_BOW_M,
            " m",
        )?;
    }
    Ok(as_built)
}

/// The stand's compliance from `[stand.as_built]`: the rod's sections and
/// the pivot's and table's tilt stiffness, each in its range when given.
fn validate_compliance(at: &Located, built: &StandAsBuiltFile) -> Result<StandCompliance> {
    let tilt_stiffness = |key: &str, stiffness: Option<f64>| {
        stiffness
            .map(|k| at.within(key, k, 10.0, 1e9, " N·m/rad").map(|()| k))
            .transpose()
    };
    Ok(StandCompliance {
        rod: validate_rod_compliance(at, built)?,
        pivot_tilt_n_m_per_rad: tilt_stiffness(
            "stand.as_built.pivot_tilt_stiffness_n_m_per_rad",
            built.pivot_tilt_stiffness_n_m_per_rad,
        )?,
        table_tilt_n_m_per_rad: tilt_stiffness(
            "stand.as_built.table_tilt_stiffness_n_m_per_rad",
            built.table_tilt_stiffness_n_m_per_rad,
        )?,
    })
}
