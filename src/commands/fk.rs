//! `basecal fk`: the tip pose of a URDF chain at given joint values.

use std::path::Path;

use anyhow::Context as _;

use crate::pose::Pose;
use crate::report::{check_fk_limits, fk_record, fk_text};
use crate::robot::urdf::{load_chain, note_inertia_problems};
use crate::robot::{Chain, ur::with_kinematics_file};

/// What `basecal fk` computed: the chain, the joint values and the tip pose
/// (its JSON is `basecal/fk@1`).
#[derive(Debug, Clone)]
pub struct FkOutcome {
    /// The chain from the URDF (with the UR kinematics file's joint origins, if given).
    pub chain: Chain,
    /// The joint values, base to tip (rad, m).
    pub joints: Vec<f64>,
    /// `base_link_from_tip_link`.
    pub base_from_tip: Pose,
}

impl serde::Serialize for FkOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        fk_record(&self.chain, &self.joints, &self.base_from_tip).serialize(serializer)
    }
}

impl crate::commands::Report for FkOutcome {
    const COMMAND: &'static str = "fk";

    fn text(&self) -> String {
        fk_text(&self.chain, &self.joints, &self.base_from_tip)
    }
}

/// `basecal fk`: loads the chain of `urdf` to `tip` (its joint origins from
/// `ur_kinematics`, if given), notes its inertia problems on stderr and
/// poses it at `joints` (within the URDF limits); an error after the
/// loading names the URDF.
pub fn fk(urdf: &Path, tip: &str, ur_kinematics: Option<&Path>, joints: Vec<f64>) -> anyhow::Result<FkOutcome> {
    let model = load_chain(urdf, tip)?;
    let model = match ur_kinematics {
        Some(file) => with_kinematics_file(model, file)?,
        None => model,
    };
    note_inertia_problems(&model);
    let base_from_tip = model
        .chain
        .forward(&joints)
        .with_context(|| format!("{}", urdf.display()))?;
    check_fk_limits(&model.chain, &joints)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("{}", urdf.display()))?;
    Ok(FkOutcome {
        chain: model.chain,
        joints,
        base_from_tip,
    })
}
