//! The needle's contacts as a wrist sensor and the runner read them: forces
//! from the solver's impulses, contact counts, the needle–cup clearance and
//! the arm–stand overlap check.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use super::TwinWorld;

impl TwinWorld {
    /// The impulse on a collider from each collider touching it over the
    /// last step (normal and friction impulses, as vectors), world, N·s.
    /// Rapier keeps each point's friction impulse in a basis it builds
    /// from the contact normal alone (`friction_basis`).
    fn contact_impulses_on(
        &self,
        collider: ColliderHandle,
    ) -> impl Iterator<Item = (ColliderHandle, na::Vector3<f64>)> + '_ {
        self.narrow_phase.contact_pairs_with(collider).map(move |pair| {
            // Impulses are those on the pair's first collider.
            let (sign, other) = if pair.collider1 == collider {
                (1.0, pair.collider2)
            } else {
                (-1.0, pair.collider1)
            };
            let mut impulse = na::Vector3::zeros();
            for manifold in pair.solver_manifolds() {
                let normal: na::Vector3<f64> = manifold.data.normal.into();
                let push = -normal;
                let [tangent1, tangent2] = friction_basis(&push);
                for point in solved_points(manifold) {
                    let data = &point.data;
                    let friction = tangent1 * data.tangent_impulse.x + tangent2 * data.tangent_impulse.y;
                    impulse += sign * (push * data.impulse + friction);
                }
            }
            (other, impulse)
        })
    }

    /// The resultant normal force of the cups on an arm's needle ball (the
    /// magnitude of the vector sum over its contact points), N: in a cone of
    /// wall angle θ pressed with F along the axis this is F, while the
    /// contact points' normal forces add up to F / sin θ.
    pub fn needle_force_n(&self, arm: usize) -> f64 {
        let collider = self.arms[arm].tip_collider;
        let mut impulse = na::Vector3::zeros();
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            for manifold in pair.solver_manifolds() {
                let normal: na::Vector3<f64> = manifold.data.normal.into();
                impulse += normal * solved_points(manifold).map(|p| p.data.impulse).sum::<f64>();
            }
        }
        impulse.norm() / self.params.dt
    }

    /// The force of the cups on an arm's needle ball over the last step, as
    /// a wrist force/torque sensor reads it once tared (the needle's own
    /// weight and inertia apart), world frame, N: every contact point's
    /// normal impulse and its friction impulse, summed as vectors, over the
    /// step. Rapier keeps each point's friction impulse in a basis it builds
    /// from the contact normal alone (`friction_basis`).
    pub fn needle_contact_force_world_n(&self, arm: usize) -> na::Vector3<f64> {
        let impulse: na::Vector3<f64> = self
            .contact_impulses_on(self.arms[arm].tip_collider)
            .map(|(_, impulse)| impulse)
            .sum();
        impulse / self.params.dt
    }

    /// The cup contacts on an arm's needle ball: (manifolds, solver contact points).
    pub fn needle_contacts(&self, arm: usize) -> (usize, usize) {
        let collider = self.arms[arm].tip_collider;
        let mut manifolds = 0;
        let mut points = 0;
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            for manifold in pair.solver_manifolds() {
                if !manifold.data.solver_contacts.is_empty() {
                    manifolds += 1;
                    points += manifold.data.solver_contacts.len();
                }
            }
        }
        (manifolds, points)
    }

    /// Whether any needle ball is closer than `margin_m` to any cup (the
    /// twin steps finely near the cups and coarsely elsewhere). A
    /// bounding-sphere test first: the exact distance query runs only for a
    /// ball that may be within the margin.
    pub fn needle_near_cup(&self, margin_m: f64) -> bool {
        for arm in &self.arms {
            let Some(ball) = self.colliders.get(arm.tip_collider) else {
                continue;
            };
            let ball_reach = ball.shape().compute_local_bounding_sphere().radius();
            for cup in self.stand.cups {
                let Some(cup) = self.colliders.get(cup) else { continue };
                let centre_gap = (ball.position().translation - cup.position().translation).length();
                let sphere = cup.shape().compute_local_bounding_sphere();
                // Every point of the cup lies within this of its collider's origin.
                let reach = ball_reach + sphere.radius() + sphere.center().length();
                if centre_gap - reach >= margin_m {
                    continue;
                }
                // Inside the cone no facet is nearer than the cone (far
                // without the exact query), and where the cone under the
                // ball is on the cup, the facets lie at most its deviation
                // farther (near without it).
                if let (Some(mesh), Some(ball_shape)) = (cup.shape().as_trimesh(), ball.shape().as_ball()) {
                    let centre = super::to_na(cup.position())
                        .inverse_transform_point(&na::Point3::from(na::Vector3::from(ball.position().translation)));
                    if let Some(cone_gap) = super::cone::cone_gap_m(mesh, ball_shape.radius, &centre) {
                        if cone_gap.gap_m >= margin_m {
                            continue;
                        }
                        if cone_gap
                            .deviation_m
                            .is_some_and(|deviation| cone_gap.gap_m + deviation < margin_m)
                        {
                            return true;
                        }
                    }
                }
                let gap =
                    rapier3d_f64::parry::query::distance(ball.position(), ball.shape(), cup.position(), cup.shape())
                        .map(|d| d.distance)
                        .unwrap_or(0.0);
                if gap < margin_m {
                    return true;
                }
            }
        }
        false
    }

    /// The first arm link overlapping a cup or a stand part: (arm, link, part).
    pub fn arm_stand_overlap(&self) -> Option<(usize, String, String)> {
        for (index, arm) in self.arms.iter().enumerate() {
            for (collider, link) in &arm.link_colliders {
                for (a, b, intersecting) in self.narrow_phase.intersection_pairs_with(*collider) {
                    if !intersecting {
                        continue;
                    }
                    let other = if a == *collider { b } else { a };
                    let part = if self.stand.cups.contains(&other) {
                        Some("a cup".to_string())
                    } else {
                        self.stand
                            .parts
                            .iter()
                            .find(|(h, _)| *h == other)
                            .map(|(_, name)| (*name).to_string())
                    };
                    if let Some(part) = part {
                        return Some((index, link.clone(), part));
                    }
                }
            }
        }
        None
    }
}

/// The points of a manifold the last step solved (those its solver
/// contacts stand for): a point left out of the solver (a cone plane
/// waiting, see `cone::ConeCupDispatcher`) keeps the impulse of the last
/// step that solved it.
fn solved_points(manifold: &ContactManifold) -> impl Iterator<Item = &TrackedContact<ContactData>> {
    manifold
        .data
        .solver_contacts
        .iter()
        .filter_map(|contact| manifold.points.get(contact.contact_indices()[0] as usize))
}

/// The friction directions rapier 0.36 gives a contact whose impulse on
/// the first body is along the unit `push`: `t1` from Duff et al.'s
/// branchless orthonormal basis ("Building an Orthonormal Basis,
/// Revisited", 2017), `t2 = push × t1`; a point's `tangent_impulse` is in
/// these directions.
fn friction_basis(push: &na::Vector3<f64>) -> [na::Vector3<f64>; 2] {
    let sign = 1.0_f64.copysign(push.z);
    let a = -1.0 / (sign + push.z);
    let b = push.x * push.y * a;
    let t1 = na::Vector3::new(b, sign + push.y * push.y * a, -push.y);
    [t1, push.cross(&t1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_friction_basis_is_orthonormal_and_right_handed() {
        for push in [
            na::Vector3::new(0.0, 0.0, 1.0),
            na::Vector3::new(0.0, 0.0, -1.0),
            na::Vector3::new(0.3, -0.4, 0.5).normalize(),
            na::Vector3::new(1e-9, 0.0, -1.0).normalize(),
            na::Vector3::new(-0.6, 0.8, 0.0),
        ] {
            let [t1, t2] = friction_basis(&push);
            for (a, b) in [(t1, t2), (t1, push), (t2, push)] {
                assert!(a.dot(&b).abs() < 1e-12, "{push:?}");
            }
            assert!((t1.norm() - 1.0).abs() < 1e-12 && (t2.norm() - 1.0).abs() < 1e-12);
            assert!((t1.cross(&t2) - push).norm() < 1e-12, "{push:?}");
        }
    }
}
