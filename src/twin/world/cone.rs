//! The cups' contact with a needle ball on the true cone rather than on its
//! facets: a rapier physics hook ([`ConeCupContacts`]).

use nalgebra as na;
use rapier3d_f64::prelude::*;

use super::to_na;

/// The cups' contact with a needle ball on the true cone: rapier finds the
/// ball's contacts with the cup's facets (one manifold per facet), and this
/// hook replaces each by the ball's contact with the same facet turned about
/// the cup axis, all facets by one angle, so that the ball lies on a facet's
/// centre line, where a facet is tangent to the true cone. The facet under
/// the ball thus carries the exact cone contact (normal, point and gap); of
/// the others, every `stride`-th from the ball ([`plane_stride`]: about
/// [`CONE_CONTACT_PLANES`] planes in all) carries the cone's tangent plane
/// at its azimuth, in pairs either side of the ball, so a ball near the axis
/// is held all round as by the facets and no neighbour pushes it sideways;
/// the rest are left out of the solver (each plane is three solver rows on
/// the arm's multibody: 12 instead of 24, with the joints' limit rows out
/// of the solver, took paper-exp1's settle step from 62.6 to 49.6 µs). The
/// true cone is the one the facets are tangent
/// to along their centre lines (`cup_mesh`): its apex is
/// the facet's apex vertex and its half angle the one of the facet's normal,
/// so the hook needs no state. Facets farther from the ball than they ever
/// lie from the cone, contacts with anything but a ball (arm links) and
/// contact points above the rim are left as rapier made them.
pub(super) struct ConeCupContacts;

impl PhysicsHooks for ConeCupContacts {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let colliders = context.colliders;
        let (Some(first), Some(second)) = (colliders.get(context.collider1), colliders.get(context.collider2)) else {
            return;
        };
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        // The cup and the ball, and whether the cup is the pair's first collider.
        let (cup, ball, cup_first) = match (first.shape().as_trimesh(), second.shape().as_ball()) {
            (Some(mesh), Some(ball)) => ((first, mesh), (second, ball), true),
            _ => match (second.shape().as_trimesh(), first.shape().as_ball()) {
                (Some(mesh), Some(ball)) => ((second, mesh), (first, ball), false),
                _ => return,
            },
        };
        let facet = if cup_first {
            rigid.manifold.subshape1
        } else {
            rigid.manifold.subshape2
        };
        if facet as usize >= cup.1.num_triangles() || rigid.solver_contacts.is_empty() {
            return;
        }
        let triangle = cup.1.triangle(facet);
        let corners = [triangle.a, triangle.b, triangle.c].map(|v| na::Point3::new(v.x, v.y, v.z));
        let cup_pose = to_na(cup.0.position());
        let centre_world: na::Vector3<f64> = ball.0.position().translation.into();
        let centre = cup_pose.inverse_transform_point(&na::Point3::from(centre_world));
        let facet_gap_m = rigid.solver_contacts[0].dist;
        let Some(contact) = cone_tangent_contact(&corners, &centre, facet_gap_m) else {
            return;
        };
        if contact
            .spacings_from_ball
            .rem_euclid(plane_stride(cup.1.num_triangles()))
            != 0
        {
            rigid.solver_contacts.clear();
            return;
        }
        let normal_in = cup_pose.rotation * contact.normal_in;
        let on_cup = cup_pose * contact.foot;
        let on_ball = na::Point3::from(centre_world) - normal_in * ball.1.radius;
        let dist = contact.centre_gap_m - ball.1.radius - cup.0.contact_skin() - ball.0.contact_skin();
        let (normal, anchor1, anchor2) = if cup_first {
            (normal_in, on_cup, on_ball)
        } else {
            (-normal_in, on_ball, on_cup)
        };
        rigid.solver_contacts.truncate(1);
        if let Some(solver_contact) = rigid.solver_contacts.first_mut() {
            solver_contact.anchor1 = anchor1.coords.into();
            solver_contact.anchor2 = anchor2.coords.into();
            solver_contact.dist = dist;
            *rigid.normal = normal.into();
        }
    }
}

/// About how many of the cone's tangent planes hold a ball (see
/// [`ConeCupContacts`]): 12, 30° apart. A ball off the axis touches only the
/// plane under it, as it touches the true cone along one line; the planes
/// either side engage only within a few contact depths of the axis, where
/// the ball is held all round. paper-exp1's readings with 12 planes are
/// within 0.11 µrad and 0.003 µm of those with all 24 of its facets'.
pub const CONE_CONTACT_PLANES: usize = 12;

/// Every how many facets from the ball the cone contact keeps a tangent
/// plane, for a cup of `facets` facets: [`CONE_CONTACT_PLANES`] planes, or
/// every facet of a cup with fewer.
pub fn plane_stride(facets: usize) -> i64 {
    (facets as f64 / CONE_CONTACT_PLANES as f64).round().max(1.0) as i64
}

/// A ball's contact with the true cone through one cup facet (see
/// [`ConeCupContacts`]), in the cup frame.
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
}

/// The plane tangent to the true cone of a cup facet `[apex, ring, ring]`
/// (tangent to the cone along its centre line) with the facets turned
/// about the axis so that `centre` lies on a centre line, and `centre`'s gap
/// to it (see [`ConeCupContacts`]). `None` (the facet's own contact stands)
/// for a degenerate facet, a facet farther from the ball (`facet_gap_m`)
/// than it ever lies from the cone, or a contact point above the ring.
fn cone_tangent_contact(
    corners: &[na::Point3<f64>; 3],
    centre: &na::Point3<f64>,
    facet_gap_m: f64,
) -> Option<ConeContact> {
    let radial2 = |p: &na::Point3<f64>| p.x * p.x + p.y * p.y;
    // The apex is the corner on the axis.
    let apex_index = (0..3).min_by(|&a, &b| radial2(&corners[a]).total_cmp(&radial2(&corners[b])))?;
    let apex = corners[apex_index];
    let ring = [corners[(apex_index + 1) % 3], corners[(apex_index + 2) % 3]];
    let across = |p: &na::Point3<f64>| na::Vector2::new(p.x - apex.x, p.y - apex.y);
    let corner_radius = across(&ring[0]).norm();
    // The facet lies at most chord² / (4·corner radius) off the cone.
    if facet_gap_m > (ring[0] - ring[1]).norm_squared() / (4.0 * corner_radius) {
        return None;
    }
    let mut facet_normal = (ring[0] - apex).cross(&(ring[1] - apex));
    if facet_normal.z < 0.0 {
        facet_normal = -facet_normal;
    }
    let facet_normal = facet_normal.try_normalize(1e-18)?;
    // Into the cup: (−cos α·û, sin α), û along the facet's centre line.
    let cos_half_angle = facet_normal.x.hypot(facet_normal.y);
    let sin_half_angle = facet_normal.z;
    if cos_half_angle <= 0.0 || corner_radius <= 0.0 {
        return None;
    }
    let centre_line = na::Vector2::new(-facet_normal.x, -facet_normal.y) / cos_half_angle;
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
    // The foot is where the ball touches the plane: above the ring it
    // would touch a cup wall that is not there.
    if foot.z > ring[0].z.min(ring[1].z) {
        return None;
    }
    Some(ConeContact {
        normal_in,
        foot,
        centre_gap_m,
        spacings_from_ball: spacings_from_ball as i64,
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
                    .filter_map(|i| cone_tangent_contact(&facet(i, n, alpha), &centre, 0.0))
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
            (2, 8, 1, 2)
        );
        // A facet whose own gap exceeds its largest distance from the cone is left alone.
        let centre = na::Point3::new(0.0, 0.0, 0.01);
        assert!(cone_tangent_contact(&facet(0, n, 0.8), &centre, 1e-3).is_none());
        assert!(cone_tangent_contact(&facet(0, n, 0.8), &centre, 1e-5).is_some());
    }
}
