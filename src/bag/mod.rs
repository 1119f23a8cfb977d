//! ROS 2 bags (docs/bags.md): `basecal import` turns a cell's rosbag2
//! recording (MCAP, CDR) into a `basecal/readings@1` file, and the twin's
//! episode can be written as one ([`write::BagWriter`], `basecal run --bag`).
//!
//! The import finds each robot's still windows (every joint's smoothed speed
//! below a threshold for a minimum time), keeps those whose nominal FK lies
//! near one of that robot's planned seat points, matches them to the
//! scene's contacts of that robot in time order (or by the contact marker),
//! and writes each window's mean joints and the stand topic's mean over the
//! same window through [`crate::readings::build`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::error::{Error, Result};
use crate::readings::{Contact, Measurement, write_readings_relative};
use crate::scene::Scene;

pub mod cdr;
pub mod read;
#[cfg(feature = "sqlite")]
pub mod sqlite;
pub mod write;

use read::{Decoded, TopicKind};

/// The stand's topic.
pub const STAND_TOPIC: &str = "/stand/joint_states";
/// The contact marker's topic.
pub const MARKER_TOPIC: &str = "/calibration/contact";
/// The stand's joint names, in the order of a reading's `[slide, angle, length]`.
pub const STAND_JOINTS: [&str; 3] = ["rail", "pivot", "rod"];

/// A robot's default joint-state topic.
pub fn robot_topic(robot: &str) -> String {
    format!("/{robot}/joint_states")
}

/// How still windows are found and accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowCriteria {
    /// Smoothing: a sample's speed is the difference of the means of the
    /// samples in the `smoothing_s` after it and before it, over `smoothing_s`, s.
    pub smoothing_s: f64,
    /// A revolute joint is still below this smoothed speed, rad/s.
    pub still_rad_per_s: f64,
    /// A prismatic joint is still below this smoothed speed, m/s.
    pub still_m_per_s: f64,
    /// A window lasts at least this, s.
    pub min_duration_s: f64,
    /// The nominal FK of the window's mean joints lies within this of a planned seat point, m.
    pub max_seat_distance_m: f64,
    /// The stand moves less than this (peak to peak, m or rad) over a window.
    pub stand_still_tolerance: f64,
}

impl Default for WindowCriteria {
    fn default() -> Self {
        WindowCriteria {
            smoothing_s: 0.05,
            still_rad_per_s: 2e-3,
            still_m_per_s: 2e-3,
            min_duration_s: 0.05,
            max_seat_distance_m: 5e-3,
            stand_still_tolerance: 1e-3,
        }
    }
}

/// What `basecal import` reads and writes.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// The bag: a `.mcap` or `.db3` file, or a bag folder (`metadata.yaml`).
    pub bag: PathBuf,
    /// Robot name → its joint-state topic (default [`robot_topic`]).
    pub topics: BTreeMap<String, String>,
    /// The window criteria.
    pub criteria: WindowCriteria,
    /// The readings file to write.
    pub out: PathBuf,
    /// Replace an existing output.
    pub overwrite: bool,
    /// Write the scene's placement as the readings' `truth` (a twin's bag).
    pub scene_truth: bool,
    /// Set the joint σ from the windows' scatter ([`sigma_from_data`]).
    pub sigma_from_data: bool,
}

/// A topic's samples: log time (s from the bag's first message) and values
/// in chain order, one flat row of `dof` values per sample (8 bytes a value).
#[derive(Debug, Clone, Default)]
struct Samples {
    time_s: Vec<f64>,
    dof: usize,
    values: Vec<f64>,
}

impl Samples {
    fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.dof..(k + 1) * self.dof]
    }

    /// The samples in time order (a split MCAP bag's files, or an MCAP
    /// file's chunks, need not be); stable, so equal times keep file order.
    fn sort_by_time(&mut self) {
        if self.time_s.is_sorted() {
            return;
        }
        let mut order: Vec<usize> = (0..self.time_s.len()).collect();
        order.sort_by(|&a, &b| self.time_s[a].total_cmp(&self.time_s[b]));
        let time_s = order.iter().map(|&k| self.time_s[k]).collect();
        let values = order.iter().flat_map(|&k| self.row(k).to_vec()).collect();
        self.time_s = time_s;
        self.values = values;
    }
}

/// A still window of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// First sample's time, s from the bag's first message.
    pub start_s: f64,
    /// Last sample's time, s.
    pub end_s: f64,
    /// Samples in it.
    pub samples: usize,
    /// Mean joints, chain order.
    pub mean: Vec<f64>,
    /// Per-joint standard deviation of the samples (divided by the count).
    pub std: Vec<f64>,
    /// Per joint, the sum of the squared deviations from the mean.
    pub sum_sq_dev: Vec<f64>,
    /// Per joint, the sum of the products of consecutive samples' deviations
    /// (the lag-1 autocovariance times the count).
    pub lag1_sum: Vec<f64>,
    /// Per joint, the smallest nonzero change between consecutive samples
    /// (a quantised encoder's step, or less); infinite when the joint never changed.
    pub min_step: Vec<f64>,
    /// Distance of the mean's nominal FK to the nearest planned seat point of its robot, m.
    pub seat_distance_m: f64,
}

/// What an import wrote.
#[derive(Debug, Clone)]
pub struct ImportReport {
    /// Per contact in scene order: its robot and window.
    pub windows: Vec<(String, Window)>,
    /// Messages read per wanted topic.
    pub messages: BTreeMap<String, usize>,
}

/// Readings contacts, each with its free-form metadata.
type ContactEntries = Vec<(Contact, Option<serde_json::Value>)>;

/// Topic → (robot index, or `None` for the stand; the joint names wanted).
type JointsOf = BTreeMap<String, (Option<usize>, Vec<String>)>;

/// What an import reads of a bag: each joint-state topic's samples and the
/// contact markers `(t_s, contact)`, from the bag's first message.
struct BagSamples {
    /// Topic → its samples, in time order.
    samples: BTreeMap<String, Samples>,
    /// The contact markers.
    markers: Vec<(f64, u32)>,
    /// Messages read per wanted topic.
    messages: BTreeMap<String, usize>,
}

/// The joint-state topic of robot `robot` under `options`.
fn topic_of(options: &ImportOptions, robot: &str) -> String {
    options.topics.get(robot).cloned().unwrap_or_else(|| robot_topic(robot))
}

/// Reads a bag and writes the readings of `scene`'s contacts.
pub fn import(scene: &Scene, options: &ImportOptions) -> Result<ImportReport> {
    let files = read::bag_files(&options.bag)?;
    // Errors after the reading name the bag's one file, or a split bag's folder.
    let bag_path = match files.files.as_slice() {
        [one] => one.clone(),
        _ => options.bag.clone(),
    };
    let mut inputs = scene.input_files();
    inputs.extend(files.files.iter().map(PathBuf::as_path));
    inputs.push(&options.bag);
    crate::output::check_paths(&inputs, &[&options.out])?;
    let criteria = &options.criteria;
    check_criteria(&options.out, criteria)?;
    let (wanted, joints_of) = wanted_topics(scene, options)?;
    let read = read_samples(&files, &wanted, &joints_of, &bag_path)?;

    // Per robot: its candidate windows, matched to its planned contacts.
    let mut chosen: Vec<Option<Window>> = vec![None; scene.contacts.len()];
    for r in 0..scene.robots.len() {
        choose_windows(scene, options, r, &read, &bag_path, &mut chosen)?;
    }

    let mut sigma = crate::sensors::solver_sigma(scene);
    let mut file_meta = json!({ "scene": scene.name, "bag": options.bag.display().to_string() });
    if options.sigma_from_data {
        let from_data = sigma_from_data(scene, &chosen, &bag_path)?;
        sigma.joint_rad = from_data.joint_rad.unwrap_or(sigma.joint_rad);
        sigma.joint_m = from_data.joint_m.unwrap_or(sigma.joint_m);
        // The scatter holds whatever noise scales with the joint value: no relative term on top.
        sigma.joint_relative = 0.0;
        file_meta["sigma_from_data"] = from_data.meta;
    }
    let (contacts, report) = window_contacts(scene, criteria, &read.samples[STAND_TOPIC], chosen, &bag_path)?;
    let mut file = crate::readings::build::scene_document(scene, &sigma)
        .contacts(contacts)
        .meta(file_meta)
        .build();
    if !options.scene_truth {
        file.truth = Default::default();
    }
    write_readings_relative(&file, &options.out, options.overwrite)?;
    Ok(ImportReport {
        windows: report,
        messages: read.messages,
    })
}

/// The topics an import reads (each robot's joint states, the stand's, the
/// markers) and the joints wanted of each joint-state topic; `--topic` may
/// name only the scene's robots, and no two of them one topic.
fn wanted_topics(scene: &Scene, options: &ImportOptions) -> Result<(BTreeMap<String, TopicKind>, JointsOf)> {
    for name in options.topics.keys() {
        if !scene.robots.iter().any(|r| &r.name == name) {
            return Err(Error::invalid(
                &scene.path,
                "robots",
                format!(
                    "--topic names robot '{}', which the scene does not have",
                    crate::names::text_escape(name)
                ),
            ));
        }
    }
    let mut wanted = BTreeMap::new();
    let mut joints_of: JointsOf = BTreeMap::new();
    for (r, robot) in scene.robots.iter().enumerate() {
        let topic = topic_of(options, &robot.name);
        let names = robot.nominal.chain.joints.iter().map(|j| j.name.clone()).collect();
        if topic == STAND_TOPIC || topic == MARKER_TOPIC || joints_of.insert(topic.clone(), (Some(r), names)).is_some()
        {
            return Err(Error::invalid(
                &options.bag,
                format!("topic '{}'", crate::names::text_escape(&topic)),
                format!(
                    "given to robot '{}' is already the stand's, the marker's or another robot's",
                    crate::names::text_escape(&robot.name)
                ),
            ));
        }
        wanted.insert(topic, TopicKind::JointState);
    }
    joints_of.insert(
        STAND_TOPIC.to_string(),
        (None, STAND_JOINTS.iter().map(|s| s.to_string()).collect()),
    );
    wanted.insert(STAND_TOPIC.to_string(), TopicKind::JointState);
    wanted.insert(MARKER_TOPIC.to_string(), TopicKind::UInt32);
    Ok((wanted, joints_of))
}

/// Streams the bag's wanted topics into samples (the joints of `joints_of`
/// in its order) and markers; every joint-state topic must have messages.
fn read_samples(
    files: &read::BagFiles,
    wanted: &BTreeMap<String, TopicKind>,
    joints_of: &JointsOf,
    bag_path: &Path,
) -> Result<BagSamples> {
    let mut samples: BTreeMap<String, Samples> = BTreeMap::new();
    let mut markers: Vec<(f64, u32)> = Vec::new();
    let mut first_ns: Option<u64> = None;
    let messages = stream_bag(files, wanted, |file, topic, index, log_ns, decoded| {
        let t0 = *first_ns.get_or_insert(log_ns);
        let time_s = (log_ns as f64 - t0 as f64) * 1e-9;
        match decoded {
            Decoded::UInt32(value) => markers.push((time_s, value)),
            Decoded::JointState(state) => {
                let Some((_, names)) = joints_of.get(topic) else {
                    return Ok(());
                };
                if !samples.contains_key(topic) {
                    samples.insert(topic.to_string(), Samples::default());
                }
                let Some(entry) = samples.get_mut(topic) else {
                    return Ok(());
                };
                entry.dof = names.len();
                for name in names {
                    let Some(at) = state.name.iter().position(|n| n == name) else {
                        return Err(Error::invalid(
                            file,
                            format!("topic '{}' message {index}", crate::names::text_escape(topic)),
                            format!(
                                "has no joint '{}' (it names {})",
                                crate::names::text_escape(name),
                                crate::names::text_escape(&state.name.join(", "))
                            ),
                        ));
                    };
                    let value = state.position[at];
                    if !value.is_finite() {
                        return Err(Error::invalid(
                            file,
                            format!("topic '{}' message {index}", crate::names::text_escape(topic)),
                            format!("joint '{}' is {value}", crate::names::text_escape(name)),
                        ));
                    }
                    entry.values.push(value);
                }
                entry.time_s.push(time_s);
            }
        }
        Ok(())
    })?;
    for topic in joints_of.keys() {
        if samples.get(topic).is_none_or(|s| s.time_s.is_empty()) {
            return Err(Error::invalid(
                bag_path,
                format!("topic '{}'", crate::names::text_escape(topic)),
                format!("has no messages (topics read: {})", topics_read(&messages)),
            ));
        }
    }
    for topic_samples in samples.values_mut() {
        topic_samples.sort_by_time();
    }
    Ok(BagSamples {
        samples,
        markers,
        messages,
    })
}

/// Robot `r`'s still windows near its planned seat points, matched to its
/// planned contacts (by marker if the bag has markers for it, else in
/// order) into `chosen`; each matched window must lie near its own seat.
fn choose_windows(
    scene: &Scene,
    options: &ImportOptions,
    r: usize,
    read: &BagSamples,
    bag_path: &Path,
    chosen: &mut [Option<Window>],
) -> Result<()> {
    let criteria = &options.criteria;
    let robot = &scene.robots[r];
    let planned: Vec<usize> = (0..scene.contacts.len())
        .filter(|&i| scene.contacts[i].robot == r)
        .collect();
    if planned.is_empty() {
        return Ok(());
    }
    let topic = topic_of(options, &robot.name);
    let seats: Vec<_> = planned
        .iter()
        .map(|&i| scene.seat_in_base(r, &scene.contacts[i].reading).0)
        .collect();
    let kinds: Vec<_> = robot.nominal.chain.joints.iter().map(|j| j.kind).collect();
    let mut windows = still_windows(&read.samples[&topic], &kinds, criteria);
    for window in &mut windows {
        let tip = robot.nominal.chain.forward(&window.mean)?.translation.vector;
        window.seat_distance_m = seats.iter().map(|s| (tip - s).norm()).fold(f64::INFINITY, f64::min);
    }
    let all_windows = windows.clone();
    windows.retain(|w| w.seat_distance_m <= criteria.max_seat_distance_m);
    let robot_markers: Vec<(f64, usize)> = read
        .markers
        .iter()
        .filter(|(_, i)| (*i as usize) < scene.contacts.len() && scene.contacts[*i as usize].robot == r)
        .map(|(t, i)| (*t, *i as usize))
        .collect();
    let matching = WindowMatching {
        scene,
        r,
        criteria,
        bag_path,
        topic,
        planned,
        windows,
        all_windows,
    };
    if robot_markers.is_empty() {
        matching.in_order(chosen)?;
    } else {
        matching.by_marker(&robot_markers, chosen)?;
    }
    matching.check_seats(chosen)
}

/// One robot's still windows while they are matched to its planned contacts.
struct WindowMatching<'a> {
    scene: &'a Scene,
    /// The robot's index in the scene.
    r: usize,
    criteria: &'a WindowCriteria,
    bag_path: &'a Path,
    /// The robot's joint-state topic.
    topic: String,
    /// The robot's planned contacts (indices into the scene's).
    planned: Vec<usize>,
    /// The still windows near a planned seat point, in time order.
    windows: Vec<Window>,
    /// Every still window, for the errors' lists.
    all_windows: Vec<Window>,
}

impl WindowMatching<'_> {
    /// The field an error names: the robot's topic.
    fn escaped_topic(&self) -> String {
        format!("topic '{}'", crate::names::text_escape(&self.topic))
    }

    /// By marker: each marked contact takes the first unused window
    /// starting after it; every planned contact must have a marker.
    fn by_marker(&self, robot_markers: &[(f64, usize)], chosen: &mut [Option<Window>]) -> Result<()> {
        let windows = &self.windows;
        let mut used = vec![false; windows.len()];
        for (t, index) in robot_markers {
            let found = (0..windows.len()).find(|&w| !used[w] && windows[w].end_s >= *t);
            match found {
                Some(w) => {
                    used[w] = true;
                    chosen[*index] = Some(windows[w].clone());
                }
                None => {
                    return Err(Error::invalid(
                        self.bag_path,
                        self.escaped_topic(),
                        format!(
                            "no still window near a cup after the marker of contacts[{index}] at t = {t:.3} s ({})",
                            list_windows(&self.all_windows, self.criteria)
                        ),
                    ));
                }
            }
        }
        if let Some(missing) = self.planned.iter().find(|&&i| chosen[i].is_none()) {
            return Err(Error::invalid(
                self.bag_path,
                format!("topic '{MARKER_TOPIC}'"),
                format!(
                    "no marker for contacts[{missing}] (robot '{}')",
                    crate::names::text_escape(&self.scene.robots[self.r].name)
                ),
            ));
        }
        Ok(())
    }

    /// In order: one window per planned contact, the n-th to the n-th.
    fn in_order(&self, chosen: &mut [Option<Window>]) -> Result<()> {
        if self.windows.len() != self.planned.len() {
            return Err(Error::invalid(
                self.bag_path,
                self.escaped_topic(),
                format!(
                    "{} still windows near a planned cup, the scene plans {} contacts of '{}': {}",
                    self.windows.len(),
                    self.planned.len(),
                    crate::names::text_escape(&self.scene.robots[self.r].name),
                    list_windows(&self.all_windows, self.criteria)
                ),
            ));
        }
        for (&index, window) in self.planned.iter().zip(&self.windows) {
            chosen[index] = Some(window.clone());
        }
        Ok(())
    }

    /// Each matched window lies near its own contact's seat point.
    fn check_seats(&self, chosen: &[Option<Window>]) -> Result<()> {
        let (scene, r) = (self.scene, self.r);
        let robot = &scene.robots[r];
        for &index in &self.planned {
            if let Some(window) = &chosen[index] {
                let seat = scene.seat_in_base(r, &scene.contacts[index].reading).0;
                let tip = robot.nominal.chain.forward(&window.mean)?.translation.vector;
                let distance = (tip - seat).norm();
                if distance > self.criteria.max_seat_distance_m {
                    return Err(Error::invalid(
                        self.bag_path,
                        self.escaped_topic(),
                        format!(
                            "the window at {:.3}-{:.3} s matched to contacts[{index}] is {:.1} mm from its seat point (more than {:.1} mm): windows out of the planned order?",
                            window.start_s,
                            window.end_s,
                            distance * 1e3,
                            self.criteria.max_seat_distance_m * 1e3
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A readings contact per chosen window, with the stand's mean over the
/// window (the stand must be still in it) and the window's statistics as
/// `meta`; and the windows per robot name for the report.
fn window_contacts(
    scene: &Scene,
    criteria: &WindowCriteria,
    stand: &Samples,
    mut chosen: Vec<Option<Window>>,
    bag_path: &Path,
) -> Result<(ContactEntries, Vec<(String, Window)>)> {
    let mut contacts = Vec::with_capacity(scene.contacts.len());
    let mut report = Vec::with_capacity(scene.contacts.len());
    for (index, planned) in scene.contacts.iter().enumerate() {
        let Some(window) = chosen[index].take() else {
            continue;
        };
        let (stand_mean, stand_std, stand_n, stand_range) = stand_over(stand, window.start_s, window.end_s);
        if stand_n == 0 {
            return Err(Error::invalid(
                bag_path,
                format!("topic '{STAND_TOPIC}'"),
                format!(
                    "no message in the window of contacts[{index}] ({:.3}-{:.3} s)",
                    window.start_s, window.end_s
                ),
            ));
        }
        if let Some(at) = stand_range.iter().position(|r| *r > criteria.stand_still_tolerance) {
            return Err(Error::invalid(
                bag_path,
                format!("topic '{STAND_TOPIC}'"),
                format!(
                    "the stand's '{}' moved by {:.3e} (more than {:.1e}) in the window of contacts[{index}] ({:.3}-{:.3} s)",
                    STAND_JOINTS[at], stand_range[at], criteria.stand_still_tolerance, window.start_s, window.end_s
                ),
            ));
        }
        let robot = &scene.robots[planned.robot];
        let meta = json!({
            "source": "bag",
            "window_start_s": window.start_s,
            "window_end_s": window.end_s,
            "window_duration_s": window.end_s - window.start_s,
            "samples": window.samples,
            "joint_std": window.std,
            "seat_distance_m": window.seat_distance_m,
            "stand_samples": stand_n,
            "stand_std": stand_std,
        });
        contacts.push((
            Contact {
                robot: robot.name.clone(),
                reading: planned.reading.at_coordinates(stand_mean),
                measurement: Measurement::Joints(window.mean.clone()),
            },
            Some(meta),
        ));
        report.push((robot.name.clone(), window));
    }
    Ok((contacts, report))
}

/// The largest lag-1 autocorrelation [`sigma_from_data`] corrects for: the
/// AR(1) variance factor `(1+ρ)/(1−ρ)` is 19 there, and a larger estimate
/// from a window of ~100 samples says more about drift than about noise.
pub const MAX_LAG1_AUTOCORRELATION: f64 = 0.9;

/// The joint σ `--sigma-from-data` sets: `None` for a joint kind no robot
/// has (the scene's value stays), and what each joint gave, for the file's `meta`.
#[derive(Debug, Clone)]
pub struct SigmaFromData {
    /// The revolute joints' σ, rad.
    pub joint_rad: Option<f64>,
    /// The prismatic joints' σ, m.
    pub joint_m: Option<f64>,
    /// Per robot and joint: sample std, lag-1 autocorrelation, fewest
    /// samples in a window, quantum, standard error and σ.
    pub meta: serde_json::Value,
}

/// The joint σ of a reading from the scatter in the matched windows
/// (docs/bags.md, "σ from the data"). A reading is a window's mean, so its
/// σ is the standard error of that mean. Per robot and joint, over that
/// robot's windows: the pooled sample variance `s² = Σ Σ (q − mean_w)² /
/// Σ (n_w − 1)`, the pooled lag-1 autocorrelation `ρ` (clamped to
/// `[0, MAX_LAG1_AUTOCORRELATION]`), and the standard error of the mean of
/// the robot's shortest window, `s·√((1+ρ)/(1−ρ)/n_min)` (the AR(1)
/// variance of a mean); floored at `quantum/√12` (the error of a mean of
/// quantised samples that noise does not dither), the quantum being the
/// smallest change seen between consecutive samples of that joint or, for a
/// joint that never changed, the scene's joint sensor `resolution`. The
/// readings format has one σ per joint kind, so each kind's σ is the
/// largest of its joints' (no joint weighed above its own scatter). A kind
/// whose joints all gave 0 (constant, no resolution stated) is an error.
pub fn sigma_from_data(scene: &Scene, chosen: &[Option<Window>], bag: &Path) -> Result<SigmaFromData> {
    use crate::robot::JointKind;
    let resolution = scene.sensors.joint.resolution;
    let mut largest: BTreeMap<&'static str, f64> = BTreeMap::new();
    let mut constant: BTreeMap<&'static str, Vec<String>> = BTreeMap::new();
    let mut per_robot = serde_json::Map::new();
    for (r, robot) in scene.robots.iter().enumerate() {
        let windows: Vec<&Window> = chosen
            .iter()
            .zip(&scene.contacts)
            .filter(|(_, c)| c.robot == r)
            .filter_map(|(w, _)| w.as_ref())
            .collect();
        let Some(n_min) = windows.iter().map(|w| w.samples).min() else {
            continue;
        };
        let dof_free: usize = windows.iter().map(|w| w.samples.saturating_sub(1)).sum();
        let mut joints = Vec::new();
        for (j, joint) in robot.nominal.chain.joints.iter().enumerate() {
            let sum_sq: f64 = windows.iter().map(|w| w.sum_sq_dev[j]).sum();
            let lag1: f64 = windows.iter().map(|w| w.lag1_sum[j]).sum();
            let s = if dof_free > 0 {
                (sum_sq / dof_free as f64).sqrt()
            } else {
                0.0
            };
            let rho = if sum_sq > 0.0 {
                (lag1 / sum_sq).clamp(0.0, MAX_LAG1_AUTOCORRELATION)
            } else {
                0.0
            };
            let standard_error = s * ((1.0 + rho) / (1.0 - rho) / n_min as f64).sqrt();
            let seen_step = windows.iter().map(|w| w.min_step[j]).fold(f64::INFINITY, f64::min);
            let quantum = if seen_step.is_finite() { seen_step } else { resolution };
            let sigma = standard_error.max(quantum / 12f64.sqrt());
            let kind = match joint.kind {
                JointKind::Revolute => "joint_rad",
                JointKind::Prismatic => "joint_m",
            };
            let entry = largest.entry(kind).or_insert(0.0);
            *entry = entry.max(sigma);
            if sigma == 0.0 {
                constant.entry(kind).or_default().push(format!(
                    "'{}' of '{}'",
                    crate::names::text_escape(&joint.name),
                    crate::names::text_escape(&robot.name)
                ));
            }
            joints.push(json!({
                "joint": joint.name,
                "sample_std": s,
                "lag1_autocorrelation": rho,
                "fewest_samples": n_min,
                "quantum": quantum,
                "standard_error": standard_error,
                "sigma": sigma,
            }));
        }
        per_robot.insert(robot.name.clone(), serde_json::Value::Array(joints));
    }
    for kind in ["joint_rad", "joint_m"] {
        let Some(value) = largest.get(kind) else {
            continue;
        };
        if *value == 0.0 {
            return Err(Error::invalid(
                bag,
                "--sigma-from-data",
                format!(
                    "every {} joint is constant in every window ({}) and the scene's [sensors] joint states no resolution: the scatter cannot set sigma.{kind} (state the encoder's resolution, or drop --sigma-from-data)",
                    if kind == "joint_rad" { "revolute" } else { "prismatic" },
                    constant.get(kind).map(|c| c.join(", ")).unwrap_or_default()
                ),
            ));
        }
        if *value > crate::readings::MAX_SIGMA {
            return Err(Error::invalid(
                bag,
                "--sigma-from-data",
                format!(
                    "the windows' scatter gives sigma.{kind} = {value:.3e}, more than {}: are the windows still?",
                    crate::readings::MAX_SIGMA
                ),
            ));
        }
    }
    let floor = |v: Option<&f64>| v.map(|v| v.max(crate::readings::MIN_SIGMA));
    let (joint_rad, joint_m) = (floor(largest.get("joint_rad")), floor(largest.get("joint_m")));
    Ok(SigmaFromData {
        joint_rad,
        joint_m,
        meta: json!({
            "joint_rad": joint_rad,
            "joint_m": joint_m,
            "joint_relative": 0.0,
            "joints": per_robot,
        }),
    })
}

fn check_criteria(out: &Path, c: &WindowCriteria) -> Result<()> {
    for (name, value) in [
        ("--smoothing-s", c.smoothing_s),
        ("--still-rad-per-s", c.still_rad_per_s),
        ("--still-m-per-s", c.still_m_per_s),
        ("--min-duration-s", c.min_duration_s),
        ("--max-seat-distance-m", c.max_seat_distance_m),
        ("--stand-still", c.stand_still_tolerance),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::invalid(out, name, format!("{value} is not a positive number")));
        }
    }
    Ok(())
}

fn topics_read(messages: &BTreeMap<String, usize>) -> String {
    if messages.is_empty() {
        return "none of the wanted ones".to_string();
    }
    messages
        .iter()
        .map(|(t, n)| format!("{} ({n})", crate::names::text_escape(t)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn list_windows(windows: &[Window], criteria: &WindowCriteria) -> String {
    if windows.is_empty() {
        return format!(
            "no still window of at least {} s at all (--min-duration-s, --still-rad-per-s)",
            criteria.min_duration_s
        );
    }
    let listed = windows
        .iter()
        .map(|w| {
            format!(
                "{:.3}-{:.3} s ({:.3} mm from a seat)",
                w.start_s,
                w.end_s,
                w.seat_distance_m * 1e3
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "still windows found: {listed} (--max-seat-distance-m {} m)",
        criteria.max_seat_distance_m
    )
}

/// The stand's mean, std, sample count and peak-to-peak range over `[start, end]`.
fn stand_over(stand: &Samples, start_s: f64, end_s: f64) -> ([f64; 3], [f64; 3], usize, [f64; 3]) {
    let from = stand.time_s.partition_point(|t| *t < start_s);
    let to = stand.time_s.partition_point(|t| *t <= end_s);
    let rows: Vec<&[f64]> = (from..to.max(from)).map(|k| stand.row(k)).collect();
    let n = rows.len();
    let mut mean = [0.0; 3];
    let mut std = [0.0; 3];
    let mut range = [0.0; 3];
    if n == 0 {
        return (mean, std, 0, range);
    }
    for j in 0..3 {
        let values = rows.iter().map(|r| r[j]);
        mean[j] = values.clone().sum::<f64>() / n as f64;
        std[j] = (values.clone().map(|v| (v - mean[j]).powi(2)).sum::<f64>() / n as f64).sqrt();
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        range[j] = hi - lo;
    }
    (mean, std, n, range)
}

/// The still windows of one robot's samples (time order), before the seat check.
fn still_windows(samples: &Samples, kinds: &[crate::robot::JointKind], c: &WindowCriteria) -> Vec<Window> {
    let n = samples.time_s.len();
    let dof = kinds.len();
    // The samples must be in time order (rosbag2 writes them so; sort if not).
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| samples.time_s[a].total_cmp(&samples.time_s[b]));
    let time: Vec<f64> = order.iter().map(|&i| samples.time_s[i]).collect();
    // Prefix sums per joint.
    let mut prefix = vec![vec![0.0; n + 1]; dof];
    for (j, sums) in prefix.iter_mut().enumerate() {
        for (k, &i) in order.iter().enumerate() {
            sums[k + 1] = sums[k] + samples.row(i)[j];
        }
    }
    let mean = |j: usize, a: usize, b: usize| (prefix[j][b] - prefix[j][a]) / (b - a) as f64;
    let still: Vec<bool> = (0..n)
        .map(|k| {
            let before = time.partition_point(|t| *t < time[k] - c.smoothing_s);
            let after = time.partition_point(|t| *t <= time[k] + c.smoothing_s);
            if k - before < 3 || after - k < 3 {
                return false;
            }
            (0..dof).all(|j| {
                let speed = (mean(j, k, after) - mean(j, before, k)).abs() / c.smoothing_s;
                let limit = match kinds[j] {
                    crate::robot::JointKind::Revolute => c.still_rad_per_s,
                    crate::robot::JointKind::Prismatic => c.still_m_per_s,
                };
                speed < limit
            })
        })
        .collect();
    let mut windows = Vec::new();
    let mut k = 0;
    while k < n {
        if !still[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && still[k] {
            k += 1;
        }
        let end = k; // exclusive
        if time[end - 1] - time[start] >= c.min_duration_s {
            let count = end - start;
            let means: Vec<f64> = (0..dof).map(|j| mean(j, start, end)).collect();
            let rows = &order[start..end];
            let (mut sum_sq_dev, mut lag1_sum, mut min_step) =
                (vec![0.0; dof], vec![0.0; dof], vec![f64::INFINITY; dof]);
            for j in 0..dof {
                // Deviations from the first sample, then from their mean: a
                // constant joint gives exactly 0 (the prefix-sum mean can be an ulp off).
                let first = samples.row(rows[0])[j];
                let value = |i: usize| samples.row(i)[j] - first;
                let shifted_mean = rows.iter().map(|&i| value(i)).sum::<f64>() / count as f64;
                sum_sq_dev[j] = rows.iter().map(|&i| (value(i) - shifted_mean).powi(2)).sum();
                for pair in rows.windows(2) {
                    let (a, b) = (value(pair[0]), value(pair[1]));
                    lag1_sum[j] += (a - shifted_mean) * (b - shifted_mean);
                    let step = (b - a).abs();
                    if step > 0.0 {
                        min_step[j] = min_step[j].min(step);
                    }
                }
            }
            let std = sum_sq_dev.iter().map(|s| (s / count as f64).sqrt()).collect();
            windows.push(Window {
                start_s: time[start],
                end_s: time[end - 1],
                samples: count,
                mean: means,
                std,
                sum_sq_dev,
                lag1_sum,
                min_step,
                seat_distance_m: f64::INFINITY,
            });
        }
    }
    windows
}

/// The import's summary: per contact its window, and the messages read.
pub fn import_text(options: &ImportOptions, report: &ImportReport) -> String {
    let mut text = format!("{}: {} contacts\n", options.out.display(), report.windows.len());
    for (index, (robot, w)) in report.windows.iter().enumerate() {
        let std_max = w.std.iter().fold(0.0_f64, |a, b| a.max(*b));
        text += &format!(
            "  contacts[{index}] {robot}: {:.3}-{:.3} s, {} samples, joint std max {:.2e}, {:.2} mm from its seat\n",
            w.start_s,
            w.end_s,
            w.samples,
            std_max,
            w.seat_distance_m * 1e3
        );
    }
    text += &format!("  messages: {}\n", topics_read(&report.messages));
    text
}

/// The format tag of `basecal import --json` (`commands::import`).
pub const IMPORT_FORMAT: &str = "basecal/import@1";

/// Streams every file of `bag` in order and calls `each(file, topic,
/// message_index, log_time_ns, decoded)` for every message on a topic of
/// `wanted` (topic → kind); `message_index` counts that topic's messages
/// from 0 across the files. MCAP files are read in file order, SQLite files
/// in timestamp order. Returns the messages read per wanted topic.
pub fn stream_bag(
    bag: &read::BagFiles,
    wanted: &BTreeMap<String, TopicKind>,
    mut each: impl FnMut(&Path, &str, usize, u64, Decoded) -> Result<()>,
) -> Result<BTreeMap<String, usize>> {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for file in &bag.files {
        match bag.storage {
            read::Storage::Mcap => {
                read::stream_messages(file, wanted, &mut counts, |t, i, ns, d| each(file, t, i, ns, d))?
            }
            read::Storage::Sqlite => stream_sqlite(file, wanted, &mut counts, |t, i, ns, d| each(file, t, i, ns, d))?,
        }
    }
    Ok(counts)
}

#[cfg(feature = "sqlite")]
fn stream_sqlite(
    path: &Path,
    wanted: &BTreeMap<String, TopicKind>,
    counts: &mut BTreeMap<String, usize>,
    each: impl FnMut(&str, usize, u64, Decoded) -> Result<()>,
) -> Result<()> {
    sqlite::stream_messages(path, wanted, counts, each)
}

#[cfg(not(feature = "sqlite"))]
fn stream_sqlite(
    path: &Path,
    _wanted: &BTreeMap<String, TopicKind>,
    _counts: &mut BTreeMap<String, usize>,
    _each: impl FnMut(&str, usize, u64, Decoded) -> Result<()>,
) -> Result<()> {
    Err(Error::FeatureDisabled {
        path: path.to_path_buf(),
        feature: "sqlite",
        message:
            "SQLite storage (.db3) needs basecal built with the `sqlite` feature (on by default); `ros2 bag convert` \
                  turns the bag into MCAP"
                .to_string(),
    })
}
