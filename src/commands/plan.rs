//! `basecal plan`: D-optimal contacts per robot against random plans
//! ([`crate::study::plan`]), the plan's files written.

use crate::error::Result;
use crate::study::plan::{PlanOutputs, PlanReport, PlanRun, PlanSpec, plan_run, run_text};

/// What `basecal plan` did: the plan and the files written; its JSON is
/// `basecal/plan@1` (the contacts are in it), its text the report followed,
/// without a plan file, by the contacts' TOML.
#[derive(Debug)]
pub struct PlanOutcome {
    /// The plan and its files.
    pub run: PlanRun,
}

impl serde::Serialize for PlanOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        PlanReport::of(&self.run).serialize(serializer)
    }
}

impl crate::commands::Report for PlanOutcome {
    const COMMAND: &'static str = "plan";

    fn text(&self) -> String {
        run_text(&self.run)
    }
}

/// `basecal plan`: plans and writes the files ([`plan_run`]).
pub fn plan(spec: &PlanSpec, outputs: &PlanOutputs) -> Result<PlanOutcome> {
    Ok(PlanOutcome {
        run: plan_run(spec, outputs)?,
    })
}
