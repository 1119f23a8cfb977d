//! A recording labels its contacts without piling the labels up (issue
//! 25): in a scene of at most 8 contacts (paper-exp1) every seat point
//! carries its `<i>: <seating error> µm` label, shown; in the kincal scene
//! (28 contacts) the seat points keep their labels hidden and one entity,
//! `world/contacts/latest`, shows the latest contact's, logged once per
//! contact when its reading is taken.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use crate::common::*;
use crate::recording::paper_exp1_in_memory;
use basecal::record::Recorder;
use basecal::scene::load_scene;
use basecal::twin::run_episode;
use re_sdk::log::{Chunk, LogMsg};
use re_sdk_types::archetypes::Points3D;
use re_sdk_types::components::{ShowLabels, Text};

/// Per `world/contacts/...` entity: its labels, and its `show_labels` values (empty if not logged).
fn contact_labels(messages: &[LogMsg]) -> BTreeMap<String, (Vec<String>, Vec<bool>)> {
    let mut seen: BTreeMap<String, (Vec<String>, Vec<bool>)> = BTreeMap::new();
    for message in messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message else {
            continue;
        };
        if store_id.kind() != re_sdk::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        if !entity.starts_with("/world/contacts/") || entity.ends_with("/tip") {
            continue;
        }
        let entry = seen.entry(entity).or_default();
        for labels in chunk.iter_component::<Text>(Points3D::descriptor_labels().component) {
            entry.0.extend(labels.iter().map(|t| t.0.to_string()));
        }
        for shown in chunk.iter_component::<ShowLabels>(Points3D::descriptor_show_labels().component) {
            entry.1.extend(shown.iter().map(|s| s.0.0));
        }
    }
    seen
}

#[test]
fn few_contacts_each_show_their_label() {
    let (scene, _, messages) = paper_exp1_in_memory();
    let seen = contact_labels(&messages);
    assert_eq!(seen.len(), scene.contacts.len(), "{:?}", seen.keys());
    for (i, _) in scene.contacts.iter().enumerate() {
        let (labels, shown) = &seen[&format!("/world/contacts/contact_{i}")];
        assert_eq!(labels.len(), 1);
        assert!(
            labels[0].starts_with(&format!("{i}: ")) && labels[0].ends_with(" µm"),
            "{labels:?}"
        );
        assert!(shown.iter().all(|s| *s), "contact {i}: labels hidden");
    }
    assert!(!seen.contains_key("/world/contacts/latest"));
}

#[test]
fn many_contacts_show_only_the_latest_label() {
    let scene = load_scene(&repo().join("scenes/ur5e-scara-6m-kincal.toml")).unwrap();
    assert!(scene.contacts.len() > 8);
    let (mut recorder, storage) = Recorder::in_memory(&scene).unwrap();
    run_episode(&scene, scene.seed, &mut recorder).unwrap();
    recorder.finish(&scene, &[]).unwrap();
    let seen = contact_labels(&storage.take());
    for (i, _) in scene.contacts.iter().enumerate() {
        let (labels, shown) = &seen[&format!("/world/contacts/contact_{i}")];
        assert!(labels[0].starts_with(&format!("{i}: ")), "{labels:?}");
        assert_eq!(shown, &vec![false], "contact {i}'s label is not hidden");
    }
    // The latest contact's label, shown, once per contact in order.
    let (labels, shown) = &seen["/world/contacts/latest"];
    let expected: Vec<String> = (0..scene.contacts.len())
        .map(|i| seen[&format!("/world/contacts/contact_{i}")].0[0].clone())
        .collect();
    assert_eq!(labels, &expected);
    assert!(shown.len() == expected.len() && shown.iter().all(|s| *s));
}
