//! `~/scan` goal bookkeeping (`ScanGoals`) and the capture's side of it (request,
//! object switch, abort) without DDS. The cancel rules are ROS 2's
//! (action_msgs/srv/CancelGoal): zero id and zero stamp cancel all, a stamp cancels
//! goals accepted at or before it, an id cancels that goal.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use linematch_nodes::node::scan_action::{cancel_target, ScanGoals, KEEP_FINISHED};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::{ScanEvent, ScanGoal, ScanResult};
use ros2_client::action::{GoalId, GoalInfo, GoalStatusEnum};
use ros2_client::action_msgs::CancelGoalResponseEnum;
use ros2_client::builtin_interfaces::Time as RosTime;

fn t(sec: i32) -> RosTime {
    RosTime::new(sec, 0)
}

fn goal() -> ScanGoal {
    ScanGoal {
        object: String::new(),
    }
}

fn done(id: &str) -> ScanResult {
    ScanResult {
        scan_id: id.into(),
        frame_count: 8,
        dropped_frames: 0,
        message: "ok".into(),
    }
}

#[test]
fn a_goal_runs_through_accepted_executing_succeeded_and_waiting_result_requests_are_answered() {
    let mut g: ScanGoals<u32> = ScanGoals::default();
    let id = GoalId::new_random();
    let (resp, why) = g.on_goal(id, goal(), t(5), Ok(()));
    assert!(resp.accepted && why.is_ok());
    assert_eq!(resp.stamp, t(5));
    assert!(g.take_changed(), "acceptance changes the status array");
    assert_eq!(g.status(id), Some(GoalStatusEnum::Accepted));
    assert!(g.pending());
    // A result request before the end waits.
    assert!(g.on_result_request(7, id).is_none());
    let (started, _) = g.start_next().unwrap();
    assert_eq!(started, id);
    assert_eq!(g.status(id), Some(GoalStatusEnum::Executing));
    assert!(g.start_next().is_none(), "one goal executes at a time");
    let replies = g.finish(id, GoalStatusEnum::Succeeded, done("scan_0000"));
    assert_eq!(replies.len(), 1);
    assert_eq!(replies[0].0, 7);
    assert_eq!(replies[0].1.status, GoalStatusEnum::Succeeded);
    assert_eq!(replies[0].1.result.scan_id, "scan_0000");
    // A late request is answered at once, an unknown goal with UNKNOWN.
    let late = g.on_result_request(8, id).unwrap();
    assert_eq!((late.0, late.1.status), (8, GoalStatusEnum::Succeeded));
    let unknown = g.on_result_request(9, GoalId::new_random()).unwrap();
    assert_eq!(unknown.1.status, GoalStatusEnum::Unknown);
    let st = g.status_array();
    assert_eq!(st.status_list.len(), 1);
    assert_eq!(st.status_list[0].status, GoalStatusEnum::Succeeded);
}

#[test]
fn rejected_and_duplicate_goals_are_not_kept() {
    let mut g: ScanGoals<u32> = ScanGoals::default();
    let id = GoalId::new_random();
    let (resp, why) = g.on_goal(id, goal(), t(1), Err("a scan is in progress".into()));
    assert!(!resp.accepted);
    assert_eq!(why.unwrap_err(), "a scan is in progress");
    assert_eq!(g.status(id), None);
    assert!(!g.take_changed());
    assert!(g.on_goal(id, goal(), t(2), Ok(())).0.accepted);
    let (dup, why) = g.on_goal(id, goal(), t(3), Ok(()));
    assert!(!dup.accepted && why.unwrap_err().contains("exists"));
}

#[test]
fn cancel_ends_an_accepted_goal_at_once_and_an_executing_one_after_its_scan_stops() {
    let mut g: ScanGoals<u32> = ScanGoals::default();
    let a = GoalId::new_random();
    let _ = g.on_goal(a, goal(), t(1), Ok(()));
    assert!(g.on_result_request(1, a).is_none());
    let (resp, replies) = g.on_cancel(&GoalInfo {
        goal_id: a,
        stamp: t(0),
    });
    assert_eq!(resp.return_code, CancelGoalResponseEnum::None);
    assert_eq!(resp.goals_canceling.len(), 1);
    assert_eq!(g.status(a), Some(GoalStatusEnum::Canceled));
    assert_eq!(replies.len(), 1, "the waiting result request is answered");
    assert_eq!(replies[0].1.status, GoalStatusEnum::Canceled);
    assert!(!g.pending());

    let b = GoalId::new_random();
    let _ = g.on_goal(b, goal(), t(2), Ok(()));
    g.start_next().unwrap();
    let (resp, replies) = g.on_cancel(&GoalInfo {
        goal_id: b,
        stamp: t(0),
    });
    assert_eq!(resp.goals_canceling.len(), 1);
    assert!(
        replies.is_empty(),
        "an executing goal ends when its scan has stopped"
    );
    assert_eq!(g.status(b), Some(GoalStatusEnum::Canceling));
    assert!(g.cancel_requested());
    assert_eq!(g.executing(), Some(b));
    // The node passes Aborted or Succeeded; a canceling goal ends CANCELED.
    g.finish(b, GoalStatusEnum::Succeeded, done("scan_0001"));
    assert_eq!(g.status(b), Some(GoalStatusEnum::Canceled));
    assert_eq!(
        g.on_result_request(3, b).unwrap().1.result.scan_id,
        "scan_0001"
    );

    // Canceling a finished goal: GOAL_TERMINATED; an unknown id: UNKNOWN_GOAL.
    let (resp, _) = g.on_cancel(&GoalInfo {
        goal_id: b,
        stamp: t(0),
    });
    assert_eq!(resp.return_code, CancelGoalResponseEnum::GoalTerminated);
    let (resp, _) = g.on_cancel(&GoalInfo {
        goal_id: GoalId::new_random(),
        stamp: t(0),
    });
    assert_eq!(resp.return_code, CancelGoalResponseEnum::UnknownGoal);
}

#[test]
fn cancel_by_stamp_and_cancel_all_follow_the_ros2_policy() {
    let mut g: ScanGoals<u32> = ScanGoals::default();
    let (a, b) = (GoalId::new_random(), GoalId::new_random());
    let _ = g.on_goal(a, goal(), t(10), Ok(()));
    g.start_next().unwrap();
    let _ = g.on_goal(b, goal(), t(20), Ok(()));
    // Accepted at or before 15 s: only `a`.
    let (resp, _) = g.on_cancel(&GoalInfo {
        goal_id: GoalId::ZERO,
        stamp: t(15),
    });
    assert_eq!(resp.goals_canceling.len(), 1);
    assert_eq!(g.status(a), Some(GoalStatusEnum::Canceling));
    assert_eq!(g.status(b), Some(GoalStatusEnum::Accepted));
    // Zero id and zero stamp: all.
    let (resp, _) = g.on_cancel(&GoalInfo {
        goal_id: GoalId::ZERO,
        stamp: t(0),
    });
    assert_eq!(
        resp.goals_canceling.len(),
        2,
        "a is still canceling, b is canceled"
    );
    assert_eq!(g.status(b), Some(GoalStatusEnum::Canceled));
}

#[test]
fn finished_goals_beyond_the_limit_are_forgotten_oldest_first() {
    let mut g: ScanGoals<u32> = ScanGoals::default();
    let ids: Vec<GoalId> = (0..KEEP_FINISHED + 3)
        .map(|_| GoalId::new_random())
        .collect();
    for (k, id) in ids.iter().enumerate() {
        let _ = g.on_goal(*id, goal(), t(k as i32 + 1), Ok(()));
        g.start_next().unwrap();
        g.finish(
            *id,
            GoalStatusEnum::Succeeded,
            done(&format!("scan_{k:04}")),
        );
    }
    assert_eq!(g.status_array().status_list.len(), KEEP_FINISHED);
    assert_eq!(g.status(ids[0]), None);
    assert_eq!(g.status(ids[2]), None);
    assert_eq!(g.status(ids[3]), Some(GoalStatusEnum::Succeeded));
}

#[test]
fn a_cancel_request_is_read_through_its_serialised_form() {
    // ros2-client's CancelGoalRequest has a private field; build one by
    // deserialising the standard layout and read it back.
    let id = GoalId::new_random();
    let info = GoalInfo {
        goal_id: id,
        stamp: t(42),
    };
    let v = serde_json::json!({ "goal_info": serde_json::to_value(&info).unwrap() });
    let req: ros2_client::action::CancelGoalRequest = serde_json::from_value(v).unwrap();
    let back = cancel_target(&req).unwrap();
    assert_eq!(back.goal_id, id);
    assert_eq!(back.stamp, t(42));
}

fn small(start: &str) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.1,
        line_positions: 6,
        supersample: 1,
        start: start.into(),
        scans: 2,
        ..CaptureParams::default()
    })
    .unwrap()
}

#[test]
fn the_capture_admits_requests_only_in_trigger_mode_and_one_at_a_time() {
    let auto = small("auto");
    assert!(auto.can_request().unwrap_err().contains("start is `auto`"));
    let mut c = small("trigger");
    assert!(c.can_request().is_ok());
    assert!(c.check_object("").is_ok());
    assert!(c.check_object("sphere").is_ok());
    assert!(c
        .check_object("teapot")
        .unwrap_err()
        .contains("unknown object `teapot`"));
    c.request_scan();
    assert!(c.can_request().unwrap_err().contains("in progress"));
    c.clear_request();
    assert!(!c.take_trigger(), "a withdrawn request starts nothing");
    c.request_scan();
    assert!(c.take_trigger());
}

#[test]
fn an_aborted_scan_emits_abort_with_the_frames_sent_and_does_not_count_as_done() {
    let mut c = small("trigger");
    let now = Time { sec: 1, nanosec: 0 };
    let id = c.next_scan_id();
    assert!(id.starts_with("scan_") && id.ends_with("Z_0000"), "{id}");
    c.start_scan(now).unwrap();
    assert_eq!(c.scan_id(), Some(id.as_str()));
    c.step(now).unwrap();
    c.step(now).unwrap();
    assert_eq!(c.frames_sent(), Some(2));
    let out = c.abort(now, "canceled through ~/scan");
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].topic, topics::SCAN_EVENTS);
    let Msg::ScanEvent(ev) = &out[0].msg else {
        panic!("not a scan event")
    };
    assert_eq!(
        (ev.event, ev.frame_count, ev.line_positions),
        (ScanEvent::ABORT, 2, 6)
    );
    assert_eq!(ev.scan_id, id);
    assert!(!c.scanning());
    assert_eq!(c.scans_done(), 0);
    assert!(
        c.abort(now, "again").is_empty(),
        "nothing runs: nothing to abort"
    );
}

#[test]
fn switching_the_object_renders_the_new_scene() {
    let mut c = small("trigger");
    let now = Time { sec: 1, nanosec: 0 };
    let frame = |c: &mut Capture| {
        c.start_scan(now).unwrap();
        let out = c.step(now).unwrap();
        let _ = c.abort(now, "test");
        match &out[0].msg {
            Msg::Image(i) => i.data.clone(),
            _ => panic!("not an image"),
        }
    };
    let gnome = frame(&mut c);
    c.set_object("sphere").unwrap();
    assert_eq!(c.params.object, "sphere");
    let sphere = frame(&mut c);
    assert_eq!(gnome.len(), sphere.len());
    assert_ne!(gnome, sphere, "another object gives other frames");
    assert!(c.set_object("teapot").is_err());
    assert_eq!(c.params.object, "sphere", "a failed switch keeps the scene");
}
