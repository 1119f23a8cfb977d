//! The cups' static friction: a rapier physics hook that gives a cup's
//! contact `stand.cup.static_friction` while the ball sticks (its surface
//! slips over the cup slower than `stand.cup.stick_speed_m_per_s`) and
//! `stand.cup.friction` while it slides.

use rapier3d_f64::prelude::*;

/// The cups' friction: kinetic while sliding, static while sticking
/// (the cups' colliders call it only where static exceeds kinetic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CupFriction {
    /// Coulomb's coefficient while the contact slides.
    pub(super) kinetic: f64,
    /// The coefficient while it sticks (at least `kinetic`).
    pub(super) stick: f64,
    /// Slower slips than this stick, m/s.
    pub(super) stick_speed_m_per_s: f64,
}

impl PhysicsHooks for CupFriction {
    /// Sets the manifold's friction from its fastest slip: the bodies'
    /// relative velocity at each contact point, across the normal. (Rapier
    /// gives a manifold one friction coefficient; the cone cup makes one
    /// manifold per tangent plane.)
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let bodies = context.bodies;
        let velocity_at = |handle: Option<RigidBodyHandle>, point: Vector| {
            handle
                .and_then(|h| bodies.get(h))
                .map_or(Vector::ZERO, |body| body.velocity_at_point(point))
        };
        let (body1, body2) = (context.rigid_body1, context.rigid_body2);
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        let normal = *rigid.normal;
        let slip_m_per_s = rigid
            .solver_contacts
            .iter()
            .map(|contact| {
                let relative = velocity_at(body1, contact.anchor1) - velocity_at(body2, contact.anchor2);
                (relative - normal * normal.dot(relative)).length()
            })
            .fold(0.0, f64::max);
        *rigid.friction = if slip_m_per_s < self.stick_speed_m_per_s {
            self.stick
        } else {
            self.kinetic
        };
    }
}
