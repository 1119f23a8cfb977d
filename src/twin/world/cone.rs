//! The cups' contact with a needle ball on the true cone rather than on its
//! facets: rapier's narrow phase for a ball against a cup
//! ([`ConeCupDispatcher`]).

use nalgebra as na;
use rapier3d_f64::geometry::{ContactData, ContactManifoldData};
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher, NonlinearRigidMotion,
    PersistentQueryDispatcher, QueryDispatcher, QueryDispatcherChain, ShapeCastHit, ShapeCastOptions, ShapeDistance,
    ShapeIntersection, TrackedContact, TypedWorkspaceData, Unsupported, WorkspaceData,
};
use rapier3d_f64::parry::shape::{PackedFeatureId, Shape, TriMesh};
use rapier3d_f64::prelude::*;

use super::to_na;

/// Rapier's narrow phase for a ball (a needle's, or an arm link's) against
/// a cone cup's mesh, on the true cone: instead of the ball's contact with
/// each facet, its contact with the facet under it turned about the cup
/// axis so that the ball lies on the facet's centre line, where the facet
/// is tangent to the true cone (the exact cone contact: normal, point and
/// gap), and, every `stride`-th facet from the ball ([`plane_stride`]:
/// about [`CONE_CONTACT_PLANES`] planes in all), the cone's tangent plane
/// at that facet's azimuth turned the same, in pairs either side of the
/// ball, so that a ball near the axis is held all round as by the facets and
/// no neighbour pushes it sideways; each plane within the prediction
/// distance is one manifold of one point, kept from step to step by its
/// facet (its warm start with it). A ball off the axis touches only the
/// plane under it, as it touches the true cone along one line. The true
/// cone is the one the facets are tangent to along their centre lines
/// (`cup_mesh`): its apex is the facet's apex vertex and its half angle the
/// one of the facet's normal. A ball whose contact with the cone would lie
/// above the rim, and every pair but a ball and a mesh, is left to parry
/// (the chained `DefaultQueryDispatcher`). The solver meets the plane
/// under the ball first, then the others by their distance from it (with
/// the plane under the ball last, `ur5e-scara-6m`'s last contact chattered
/// for 3 s). With 12 planes instead of 24 and the joints' limit rows out of
/// the solver, paper-exp1's settle step went from 62.6 to 49.6 µs (each
/// plane is three solver rows on the arm's multibody); computing the planes
/// here instead of correcting parry's facet contacts in a physics hook
/// (and from the cup's cone, one `sin_cos` a plane) took its episode from
/// 694 to 595 M instructions; 6 planes instead of 12 took it to 532 M. A
/// ball that friction holds off the axis rests where 192 facets hold it
/// since friction is solved in rapier's biased pass too (`TwinWorld::build`;
/// docs/validation.md, "The cone cup against polygonal cups").
#[derive(Debug, Clone, Copy)]
pub(super) struct ConeCupDispatcher;

/// The workspace of a ball-cup pair whose manifolds [`ConeCupDispatcher`]
/// made (rapier rebuilds a composite pair's solver graph entry each step
/// when the pair has a workspace, as for parry's mesh manifolds).
#[derive(Debug, Clone, Copy)]
struct ConeWorkspace;

impl ConeCupDispatcher {
    /// The narrow phase of a world with cone cups: this, then parry's.
    pub(super) fn with_parry() -> QueryDispatcherChain<ConeCupDispatcher, DefaultQueryDispatcher> {
        QueryDispatcher::chain(ConeCupDispatcher, DefaultQueryDispatcher)
    }
}

impl WorkspaceData for ConeWorkspace {
    fn as_typed_workspace_data(&self) -> TypedWorkspaceData<'_> {
        TypedWorkspaceData::Custom
    }

    fn clone_dyn(&self) -> Box<dyn WorkspaceData> {
        Box::new(*self)
    }
}

impl QueryDispatcher for ConeCupDispatcher {
    fn intersection_test(&self, _: &Pose, _: &dyn Shape, _: &dyn Shape) -> Result<ShapeIntersection, Unsupported> {
        Err(Unsupported)
    }

    fn distance(&self, _: &Pose, _: &dyn Shape, _: &dyn Shape) -> Result<ShapeDistance, Unsupported> {
        Err(Unsupported)
    }

    fn contact(&self, _: &Pose, _: &dyn Shape, _: &dyn Shape, _: Real) -> Result<Option<Contact>, Unsupported> {
        Err(Unsupported)
    }

    fn closest_points(&self, _: &Pose, _: &dyn Shape, _: &dyn Shape, _: Real) -> Result<ClosestPoints, Unsupported> {
        Err(Unsupported)
    }

    fn cast_shapes(
        &self,
        _: &Pose,
        _: Vector,
        _: &dyn Shape,
        _: &dyn Shape,
        _: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }

    fn cast_shapes_nonlinear(
        &self,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: Real,
        _: Real,
        _: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for ConeCupDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        let ours = workspace
            .as_ref()
            .is_some_and(|w| matches!(w.0.as_typed_workspace_data(), TypedWorkspaceData::Custom));
        let planes = match (g1.as_trimesh(), g2.as_ball(), g2.as_trimesh(), g1.as_ball()) {
            (Some(mesh), Some(ball), ..) => cone_planes(mesh, ball.radius, &to_na(pos12), prediction),
            (_, _, Some(mesh), Some(ball)) => cone_planes(mesh, ball.radius, &to_na(&pos12.inverse()), prediction),
            _ => None,
        };
        let Some(planes) = planes else {
            // Parry's facet contacts, on a workspace of its own.
            if ours {
                *workspace = None;
                manifolds.clear();
            }
            return Err(Unsupported);
        };
        if !ours {
            *workspace = Some(ContactManifoldsWorkspace(Box::new(ConeWorkspace)));
            manifolds.clear();
        }
        let cup_first = g1.as_trimesh().is_some();
        let facet_of = |m: &ContactManifold<ContactManifoldData, ContactData>| {
            if cup_first { m.subshape1 } else { m.subshape2 }
        };
        // A facet's manifold (its warm start with it) stays while its plane
        // is within reach, and while the plane is not kept (the ball's
        // facet changed parity) it waits out of the solver, as parry's
        // manifold of that facet waited with its contacts cleared; a kept
        // plane out of reach loses it, as parry's does.
        manifolds.retain_mut(|m| {
            let facet = facet_of(m);
            if planes.reached.iter().any(|p| p.facet == facet) {
                return true;
            }
            if planes.out_of_reach.contains(&facet) {
                return false;
            }
            for point in &mut m.points {
                point.dist = PARKED_GAP_M;
            }
            true
        });
        for plane in &planes.reached {
            let (n1, n2, p1, p2, f1, f2) = if cup_first {
                (
                    plane.normal_in,
                    -plane.normal_in_ball,
                    plane.foot,
                    plane.on_ball,
                    PackedFeatureId::face(plane.facet),
                    PackedFeatureId::face(0),
                )
            } else {
                (
                    -plane.normal_in_ball,
                    plane.normal_in,
                    plane.on_ball,
                    plane.foot,
                    PackedFeatureId::face(0),
                    PackedFeatureId::face(plane.facet),
                )
            };
            let point = TrackedContact::new(
                Vector::new(p1.x, p1.y, p1.z),
                Vector::new(p2.x, p2.y, p2.z),
                f1,
                f2,
                plane.gap_m,
            );
            let index = match manifolds.iter().position(|m| facet_of(m) == plane.facet) {
                Some(index) => index,
                None => {
                    let (s1, s2) = if cup_first { (plane.facet, 0) } else { (0, plane.facet) };
                    manifolds.push(ContactManifold::with_data(s1, s2, ContactManifoldData::default()));
                    manifolds.len() - 1
                }
            };
            let manifold = &mut manifolds[index];
            manifold.local_n1 = Vector::new(n1.x, n1.y, n1.z);
            manifold.local_n2 = Vector::new(n2.x, n2.y, n2.z);
            match manifold.points.as_mut_slice() {
                [only] => only.copy_geometry_from(point),
                _ => {
                    manifold.points.clear();
                    manifold.points.push(point);
                }
            }
        }
        // The plane under the ball first, then the others by their distance
        // from it: the solver meets the planes in this order. Each facet has
        // one manifold, so the keys are distinct and an unstable sort gives
        // the one order; most steps keep last step's (the manifolds are
        // large to move: checking is cheaper than sorting).
        let facets = planes.facet_count as i64;
        let under = planes.under as i64;
        let solver_order = |m: &ContactManifold<ContactManifoldData, ContactData>| {
            let from_under = (facet_of(m) as i64 - under).rem_euclid(facets);
            from_under.min(facets - from_under) * 2 + i64::from(from_under > facets / 2)
        };
        if !manifolds.is_sorted_by_key(solver_order) {
            manifolds.sort_unstable_by_key(solver_order);
        }
        Ok(())
    }

    fn contact_manifold_convex_convex(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Option<&dyn NormalConstraints>,
        _: Option<&dyn NormalConstraints>,
        _: Real,
        _: &mut ContactManifold<ContactManifoldData, ContactData>,
    ) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
}

/// The gap of a facet's contact point while the facet's plane waits out
/// of the solver (far beyond any prediction distance), m.
const PARKED_GAP_M: f64 = 1.0;

/// A ball's contact planes with a cup's true cone (see [`ConeCupDispatcher`]).
#[derive(Debug, Clone, PartialEq)]
struct ConePlanes {
    /// The planes within the prediction distance.
    reached: Vec<ConePlane>,
    /// The facets of the other planes.
    out_of_reach: Vec<u32>,
    /// The facet under the ball.
    under: u32,
    /// The cup's facets.
    facet_count: u32,
}

/// One of a ball's contact planes with a cup's true cone (see
/// [`ConeCupDispatcher`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ConePlane {
    /// The facet whose tangent plane this is.
    facet: u32,
    /// The plane's unit normal into the cup, in the cup frame.
    normal_in: na::Vector3<f64>,
    /// The same normal in the ball's frame.
    normal_in_ball: na::Vector3<f64>,
    /// The ball centre's foot on the plane, in the cup frame.
    foot: na::Point3<f64>,
    /// The ball's point nearest the plane, in the ball's frame.
    on_ball: na::Point3<f64>,
    /// The ball's gap to the plane (negative: into it), m.
    gap_m: f64,
}

/// A cup facet `[apex, ring, ring]` as `cup_mesh` makes it, in the cup frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Facet {
    /// The corner on the axis.
    apex: na::Point3<f64>,
    /// The two ring corners.
    ring: [na::Point3<f64>; 2],
    /// The ring corners' distance from the axis, m.
    corner_radius: f64,
    /// The facet's unit normal, up.
    normal: na::Vector3<f64>,
    /// Its part across the axis: the cosine of the cone's half angle.
    cos_half_angle: f64,
}

impl Facet {
    /// The facet of three corners; `None` for a degenerate one.
    fn of(corners: &[na::Point3<f64>; 3]) -> Option<Facet> {
        let radial2 = |p: &na::Point3<f64>| p.x * p.x + p.y * p.y;
        let apex_index = (0..3).min_by(|&a, &b| radial2(&corners[a]).total_cmp(&radial2(&corners[b])))?;
        let apex = corners[apex_index];
        let ring = [corners[(apex_index + 1) % 3], corners[(apex_index + 2) % 3]];
        let corner_radius = na::Vector2::new(ring[0].x - apex.x, ring[0].y - apex.y).norm();
        let mut normal = (ring[0] - apex).cross(&(ring[1] - apex));
        if normal.z < 0.0 {
            normal = -normal;
        }
        let normal = normal.try_normalize(1e-18)?;
        let cos_half_angle = normal.x.hypot(normal.y);
        (cos_half_angle > 0.0 && corner_radius > 0.0).then_some(Facet {
            apex,
            ring,
            corner_radius,
            normal,
            cos_half_angle,
        })
    }

    /// The unit direction of the facet's centre line across the axis, out
    /// from the apex.
    fn centre_line(&self) -> na::Vector2<f64> {
        na::Vector2::new(-self.normal.x, -self.normal.y) / self.cos_half_angle
    }
}

/// The true cone of a cup mesh laid out as `cup_mesh` makes it (apex
/// first, the facets in order counter-clockwise from above, each tangent
/// to the cone along its centre line), in the cup frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CupCone {
    /// The apex.
    apex: na::Point3<f64>,
    /// cos and sin of the half angle.
    cos_half_angle: f64,
    sin_half_angle: f64,
    /// The height of the facets' ring.
    ring_z: f64,
    /// The facets' spacing, rad.
    spacing: f64,
    /// Facet 0's centre line's azimuth, rad.
    first_azimuth: f64,
    /// The facets.
    facets: usize,
    /// How far a facet lies at most outside the cone (at its ring corners), m.
    facet_deviation_m: f64,
}

impl CupCone {
    /// The cone of `mesh`, from its facet 0; `None` for a degenerate facet.
    fn of(mesh: &TriMesh) -> Option<CupCone> {
        let triangle = mesh.triangle(0);
        let facet = Facet::of(&[triangle.a, triangle.b, triangle.c].map(|v| na::Point3::new(v.x, v.y, v.z)))?;
        let centre_line = facet.centre_line();
        let ring = facet.ring;
        Some(CupCone {
            apex: facet.apex,
            cos_half_angle: facet.cos_half_angle,
            sin_half_angle: facet.normal.z,
            ring_z: ring[0].z.min(ring[1].z),
            spacing: std::f64::consts::TAU / mesh.num_triangles() as f64,
            first_azimuth: centre_line.y.atan2(centre_line.x),
            facets: mesh.num_triangles(),
            facet_deviation_m: (ring[0] - ring[1]).norm_squared() / (4.0 * facet.corner_radius),
        })
    }

    /// The ball centre's azimuth about the axis and the facet under it.
    fn azimuth_and_facet(&self, centre: &na::Point3<f64>) -> (f64, usize) {
        let azimuth = (centre.y - self.apex.y).atan2(centre.x - self.apex.x);
        let from_first = (azimuth - self.first_azimuth) / self.spacing;
        (
            azimuth,
            (from_first.round() as i64).rem_euclid(self.facets as i64) as usize,
        )
    }

    /// The tangent plane at `azimuth`: its unit normal into the cup, the
    /// centre's distance from it (positive inside) and the centre's foot on it.
    fn plane(&self, azimuth: f64, centre: &na::Point3<f64>) -> (na::Vector3<f64>, f64, na::Point3<f64>) {
        let (sin, cos) = azimuth.sin_cos();
        let normal_in = na::Vector3::new(
            -self.cos_half_angle * cos,
            -self.cos_half_angle * sin,
            self.sin_half_angle,
        );
        let centre_gap_m = (centre - self.apex).dot(&normal_in);
        (normal_in, centre_gap_m, centre - normal_in * centre_gap_m)
    }
}

/// A ball's distance from the true cone of a cup, for a ball centre inside
/// the (unbounded) cone: see [`cone_gap_m`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ConeGap {
    /// The ball's distance from the cone, m (negative: into it). No point of
    /// the cup's mesh is nearer: every facet lies on a tangent plane, outside
    /// the cone, and a segment from a point inside a convex region to one
    /// outside it crosses its boundary.
    pub gap_m: f64,
    /// How much farther than `gap_m` the facets can lie where the ball's
    /// nearest point on the cone is on the cup (below the ring), m; `None`
    /// where it is above the ring (the cup's wall is not there, and only the
    /// lower bound holds).
    pub deviation_m: Option<f64>,
}

/// The [`ConeGap`] of a ball of `radius_m` centred at `centre` (cup frame)
/// in the cup `mesh`; `None` for a centre outside the cone (or a degenerate mesh).
pub(super) fn cone_gap_m(mesh: &TriMesh, radius_m: f64, centre: &na::Point3<f64>) -> Option<ConeGap> {
    let cone = CupCone::of(mesh)?;
    let (azimuth, _) = cone.azimuth_and_facet(centre);
    let (_, centre_gap_m, foot) = cone.plane(azimuth, centre);
    (centre_gap_m >= 0.0).then_some(ConeGap {
        gap_m: centre_gap_m - radius_m,
        deviation_m: (foot.z <= cone.ring_z).then_some(cone.facet_deviation_m),
    })
}

/// A ball's contact planes with the true cone of the cup `mesh` (see
/// [`ConeCupDispatcher`]), `cup_from_ball` the ball's pose in the cup frame:
/// those within `prediction_m`; `None` where parry's facet contacts stand
/// (a degenerate mesh, or the ball's contact with the cone above the rim).
fn cone_planes(
    mesh: &TriMesh,
    radius_m: f64,
    cup_from_ball: &crate::pose::Pose,
    prediction_m: f64,
) -> Option<ConePlanes> {
    let cone = CupCone::of(mesh)?;
    let centre = na::Point3::from(cup_from_ball.translation.vector);
    let (azimuth, under) = cone.azimuth_and_facet(&centre);
    let facets = cone.facets as i64;
    let stride = plane_stride(cone.facets);
    let ball_from_cup = cup_from_ball.rotation.inverse();
    let half = facets / 2;
    let mut planes = ConePlanes {
        reached: Vec::with_capacity(CONE_CONTACT_PLANES + 1),
        out_of_reach: Vec::new(),
        under: under as u32,
        facet_count: facets as u32,
    };
    for spacings in (-half + 1..=half).filter(|s| s.rem_euclid(stride) == 0) {
        let facet = (under as i64 + spacings).rem_euclid(facets) as u32;
        let (normal_in, centre_gap_m, foot) = cone.plane(azimuth + spacings as f64 * cone.spacing, &centre);
        // Above the ring the ball would touch a cup wall that is not there.
        if foot.z > cone.ring_z {
            if spacings == 0 {
                return None;
            }
            planes.out_of_reach.push(facet);
            continue;
        }
        let gap_m = centre_gap_m - radius_m;
        if gap_m >= prediction_m {
            planes.out_of_reach.push(facet);
            continue;
        }
        let normal_in_ball = ball_from_cup * normal_in;
        planes.reached.push(ConePlane {
            facet,
            normal_in,
            normal_in_ball,
            foot,
            on_ball: na::Point3::from(-normal_in_ball * radius_m),
            gap_m,
        });
    }
    Some(planes)
}

/// About how many of the cone's tangent planes hold a ball (see
/// [`ConeCupDispatcher`]): 6, 60° apart. A ball off the axis touches only the
/// plane under it, as it touches the true cone along one line; the planes
/// either side engage only within a few contact depths of the axis, where
/// the ball is held all round. The shipped scenes' readings with 6 planes
/// are within 0.35 µrad and 0.06 µm of those with 12 (paper-exp1's with 12
/// within 0.11 µrad and 0.003 µm of all 24 of its facets'), and as close
/// to the converged reference.
pub const CONE_CONTACT_PLANES: usize = 6;

/// Every how many facets from the ball the cone contact keeps a tangent
/// plane, for a cup of `facets` facets: [`CONE_CONTACT_PLANES`] planes, or
/// every facet of a cup with fewer.
pub fn plane_stride(facets: usize) -> i64 {
    (facets as f64 / CONE_CONTACT_PLANES as f64).round().max(1.0) as i64
}

/// A ball's contact with the true cone through one cup facet (see
/// [`ConeCupDispatcher`]), in the cup frame: the tests' reference, facet by
/// facet, for [`cone_planes`].
#[cfg(test)]
#[derive(Debug, Clone, Copy, PartialEq)]
struct ConeContact {
    /// The tangent plane's unit normal, into the cup.
    normal_in: na::Vector3<f64>,
    /// The ball centre's foot on the tangent plane (on the true cone for
    /// the facet under the ball).
    foot: na::Point3<f64>,
    /// The ball centre's distance from the tangent plane (positive inside), m.
    centre_gap_m: f64,
    /// How many facet spacings the facet lies from the ball (0: the facet
    /// under the ball), signed.
    spacings_from_ball: i64,
    /// Whether the foot lies above the ring, where the ball would touch a
    /// cup wall that is not there.
    above_rim: bool,
}

/// The plane tangent to the true cone of a cup facet `[apex, ring, ring]`
/// (tangent to the cone along its centre line) with the facets turned
/// about the axis so that `centre` lies on a centre line, and `centre`'s gap
/// to it (see [`ConeCupDispatcher`]). `None` for a degenerate facet.
#[cfg(test)]
fn cone_tangent_contact(corners: &[na::Point3<f64>; 3], centre: &na::Point3<f64>) -> Option<ConeContact> {
    let facet = Facet::of(corners)?;
    let (apex, ring, corner_radius, cos_half_angle) =
        (facet.apex, facet.ring, facet.corner_radius, facet.cos_half_angle);
    let across = |p: &na::Point3<f64>| na::Vector2::new(p.x - apex.x, p.y - apex.y);
    // Into the cup: (−cos α·û, sin α), û along the facet's centre line.
    let sin_half_angle = facet.normal.z;
    let centre_line = facet.centre_line();
    // The facets' spacing: twice the angle from the centre line to a ring corner.
    let spacing = 2.0
        * (centre_line.dot(&across(&ring[0])) / corner_radius)
            .clamp(-1.0, 1.0)
            .acos();
    if spacing <= 0.0 {
        return None;
    }
    // The facets turned about the axis so that the ball lies on a centre
    // line: by the ball's azimuth from its facet's centre line, within half
    // a spacing either way (the same turn for every facet).
    let ball = across(centre);
    let from_centre = centre_line.perp(&ball).atan2(centre_line.dot(&ball));
    let spacings_from_ball = (from_centre / spacing).round();
    let turn = from_centre - spacings_from_ball * spacing;
    let (sin_turn, cos_turn) = turn.sin_cos();
    let towards = na::Vector2::new(
        centre_line.x * cos_turn - centre_line.y * sin_turn,
        centre_line.x * sin_turn + centre_line.y * cos_turn,
    );
    let normal_in = na::Vector3::new(-cos_half_angle * towards.x, -cos_half_angle * towards.y, sin_half_angle);
    let centre_gap_m = (centre - apex).dot(&normal_in);
    let foot = centre - normal_in * centre_gap_m;
    Some(ConeContact {
        normal_in,
        foot,
        centre_gap_m,
        spacings_from_ball: spacings_from_ball as i64,
        above_rim: foot.z > ring[0].z.min(ring[1].z),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Facet `i` of `n` of a cup as `cup_mesh` builds it: half angle
    /// `alpha`, apex at the origin, rim radius 8 mm.
    fn facet(i: usize, n: usize, alpha: f64) -> [na::Point3<f64>; 3] {
        let rim = 0.008;
        let corner = rim / (std::f64::consts::PI / n as f64).cos();
        let at = |k: f64| {
            let angle = k / n as f64 * std::f64::consts::TAU;
            na::Point3::new(corner * angle.cos(), corner * angle.sin(), rim / alpha.tan())
        };
        [na::Point3::origin(), at(i as f64 + 0.5), at(i as f64 + 1.5)]
    }

    #[test]
    fn a_ball_meets_the_true_cone_through_the_facet_under_it() {
        let (n, radius) = (24, 0.0015);
        for alpha_deg in [45.0_f64, 65.0] {
            let alpha = alpha_deg.to_radians();
            for (azimuth, offset) in [(0.3_f64, 0.0025), (-2.0, 0.0005), (1.0, 1e-6), (0.0, 0.0)] {
                // A ball centre `radius` inside the true cone.
                let height = (radius + offset * alpha.cos()) / alpha.sin();
                let centre = na::Point3::new(offset * azimuth.cos(), offset * azimuth.sin(), height);
                let contacts: Vec<ConeContact> = (0..n)
                    .filter_map(|i| cone_tangent_contact(&facet(i, n, alpha), &centre))
                    .collect();
                assert_eq!(contacts.len(), n);
                // The true cone's contact is among them, and no plane is nearer.
                let nearest = contacts
                    .iter()
                    .min_by(|a, b| a.centre_gap_m.total_cmp(&b.centre_gap_m))
                    .unwrap();
                assert!((nearest.centre_gap_m - radius).abs() < 1e-15, "{alpha_deg} {azimuth}");
                if offset > 0.0 {
                    // The facet under the ball is 0 spacings from it, and each
                    // facet lies a distinct number of spacings from it.
                    assert_eq!(nearest.spacings_from_ball, 0, "{alpha_deg} {azimuth}");
                    let mut spacings: Vec<i64> = contacts
                        .iter()
                        .map(|c| c.spacings_from_ball.rem_euclid(n as i64))
                        .collect();
                    spacings.sort_unstable();
                    spacings.dedup();
                    assert_eq!(spacings.len(), n, "{alpha_deg} {azimuth}");
                    let normal_azimuth = (-nearest.normal_in.y).atan2(-nearest.normal_in.x);
                    assert!((normal_azimuth - azimuth).abs() < 1e-12, "{alpha_deg} {azimuth}");
                }
                // The other planes come in pairs either side of the ball.
                let mut gaps: Vec<f64> = contacts.iter().map(|c| c.centre_gap_m).collect();
                gaps.sort_by(f64::total_cmp);
                for pair in gaps[1..n - 1].chunks(2) {
                    assert!((pair[0] - pair[1]).abs() < 1e-12, "{gaps:?}");
                }
            }
        }
        assert_eq!(
            (plane_stride(24), plane_stride(96), plane_stride(8), plane_stride(18)),
            (4, 16, 1, 3)
        );
        // A foot above the ring is marked.
        let high = na::Point3::new(0.009, 0.0, 0.012);
        assert!(cone_tangent_contact(&facet(23, n, 0.8), &high).unwrap().above_rim);
        let low = na::Point3::new(0.0, 0.0, 0.003);
        assert!(!cone_tangent_contact(&facet(0, n, 0.8), &low).unwrap().above_rim);
    }

    /// A cup mesh of `n` facets as `cup_mesh` lays it out (apex first, the
    /// ring counter-clockwise from above), half angle `alpha`, rim 8 mm.
    fn cup(n: usize, alpha: f64) -> TriMesh {
        let mut vertices = vec![Vector::new(0.0, 0.0, 0.0)];
        vertices.extend((0..n).map(|i| {
            let [_, corner, _] = facet(i, n, alpha);
            Vector::new(corner.x, corner.y, corner.z)
        }));
        let triangles: Vec<[u32; 3]> = (0..n as u32).map(|i| [0, 1 + i, 1 + (i + 1) % n as u32]).collect();
        TriMesh::new(vertices, triangles).unwrap()
    }

    #[test]
    fn a_ball_in_a_cup_meets_every_strideth_tangent_plane_of_its_cone() {
        let (n, radius, alpha) = (24, 0.0015, 50.0_f64.to_radians());
        let mesh = cup(n, alpha);
        // A ball 1 mm off the axis, 1 µm into the cone, its frame turned.
        let (azimuth, offset) = (0.7_f64, 0.001);
        let height = (radius - 1e-6 + offset * alpha.cos()) / alpha.sin();
        let cup_from_ball = crate::pose::Pose::from_parts(
            na::Translation3::new(offset * azimuth.cos(), offset * azimuth.sin(), height),
            na::UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
        );
        let planes = cone_planes(&mesh, radius, &cup_from_ball, 0.002).unwrap().reached;
        let stride = plane_stride(n);
        assert_eq!(planes.len(), n / stride as usize);
        let mut facets: Vec<u32> = planes.iter().map(|p| p.facet).collect();
        facets.sort_unstable();
        facets.dedup();
        assert_eq!(facets.len(), n / stride as usize);
        // The plane under the ball is the cone's: 1 µm deep, its normal at the ball's azimuth.
        let under = planes.iter().min_by(|a, b| a.gap_m.total_cmp(&b.gap_m)).unwrap();
        assert!((under.gap_m + 1e-6).abs() < 1e-15, "{}", under.gap_m);
        assert!(((-under.normal_in.y).atan2(-under.normal_in.x) - azimuth).abs() < 1e-12);
        // Its points: the foot on the cone, the ball's point nearest it.
        let centre = na::Point3::from(cup_from_ball.translation.vector);
        assert!((under.foot - (centre - under.normal_in * (radius - 1e-6))).norm() < 1e-15);
        let on_ball = cup_from_ball * under.on_ball;
        assert!((on_ball - (centre - under.normal_in * radius)).norm() < 1e-15);
        // Each is the per-facet tangent plane turned to the ball.
        for plane in &planes {
            let contact = cone_tangent_contact(&facet(plane.facet as usize, n, alpha), &centre).unwrap();
            assert!(
                (contact.normal_in - plane.normal_in).norm() < 1e-13,
                "facet {} {:?} {:?}",
                plane.facet,
                contact.normal_in,
                plane.normal_in
            );
            assert_eq!(contact.spacings_from_ball.rem_euclid(stride), 0);
        }
        // A short prediction keeps only the planes it reaches.
        let near = cone_planes(&mesh, radius, &cup_from_ball, 1e-5).unwrap();
        assert!(!near.reached.is_empty() && near.reached.iter().all(|p| p.gap_m < 1e-5));
        assert_eq!(near.reached.len() + near.out_of_reach.len(), n / stride as usize);
        // The cone gap bounds the facets' distance from below, within the
        // facets' deviation from the cone.
        let under_ball = cone_gap_m(&mesh, radius, &centre).unwrap();
        assert!((under_ball.gap_m + 1e-6).abs() < 1e-15, "{under_ball:?}");
        let mut deviation = 0.0;
        for (offset, height) in [(0.001, 0.004), (0.003, 0.006), (0.0, 0.003), (0.005, 0.0066)] {
            let centre = na::Point3::new(offset * 0.4_f64.cos(), offset * 0.4_f64.sin(), height);
            let cone_gap = cone_gap_m(&mesh, radius, &centre).unwrap();
            let gap = cone_gap.gap_m;
            deviation = cone_gap.deviation_m.unwrap();
            let ball = Ball::new(radius);
            let facets = rapier3d_f64::parry::query::distance(
                &Pose::IDENTITY,
                &mesh,
                &Pose::from_translation(Vector::new(centre.x, centre.y, centre.z)),
                &ball,
            )
            .unwrap()
            .distance;
            assert!(
                facets >= gap.max(0.0) - 1e-12 && facets <= gap.max(0.0) + deviation + 1e-12,
                "{facets} {gap}"
            );
        }
        assert!(deviation > 0.0 && deviation < 2e-4, "{deviation}");
        // Above the ring (on the axis and off it) the cone gap is only a
        // lower bound of the distance to the facets.
        for centre in [na::Point3::new(0.0, 0.0, 0.03), na::Point3::new(0.006, 0.002, 0.02)] {
            let cone_gap = cone_gap_m(&mesh, radius, &centre).unwrap();
            assert_eq!(cone_gap.deviation_m, None);
            let facets = rapier3d_f64::parry::query::distance(
                &Pose::IDENTITY,
                &mesh,
                &Pose::from_translation(Vector::new(centre.x, centre.y, centre.z)),
                &Ball::new(radius),
            )
            .unwrap()
            .distance;
            assert!(
                facets >= cone_gap.gap_m - 1e-12 && facets > cone_gap.gap_m + 1e-4,
                "{facets} {cone_gap:?}"
            );
        }
        // A centre outside the cone is left to the exact query.
        assert!(cone_gap_m(&mesh, radius, &na::Point3::new(0.009, 0.0, 0.004)).is_none());
        // A ball above the rim is left to parry.
        let above = crate::pose::Pose::from_parts(
            na::Translation3::new(0.0095, 0.0, 0.0085),
            na::UnitQuaternion::identity(),
        );
        assert!(cone_planes(&mesh, radius, &above, 0.002).is_none());
    }
}
