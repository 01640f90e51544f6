//! The `~/scan` action of `stereo_capture` (`linematch_msgs/action/Scan`): goal
//! bookkeeping as a pure state machine ([`ScanGoals`], driven by tests without
//! DDS) and the ros2-client action server it answers through ([`ScanActionPort`]).
//!
//! Goal life cycle, as in ROS 2's action design: a goal is ACCEPTED when the
//! capture can take it (`start: trigger`, no scan running or pending, scans left,
//! a known object), else rejected; it becomes EXECUTING when its scan starts;
//! after the scan's COMPLETE, SUCCEEDED (or ABORTED) with `line_matcher`'s end
//! of the scan ([`super::matcher_end`], the capture loop waits for it, bounded);
//! CANCELED when a cancel request
//! reaches it (an accepted goal at once, an executing one after its scan is
//! aborted with a `ScanEvent` ABORT); ABORTED when the scan could not run (e.g. the
//! requested object failed to render). Result requests for goals still running are
//! answered when the goal ends; the last [`KEEP_FINISHED`] finished goals keep
//! their results.

use std::collections::VecDeque;

use msgs::linematch_msgs::{ScanFeedback, ScanGoal, ScanResult};
use ros2_client::action::{
    ActionServer, CancelGoalRequest, CancelGoalResponse, GetResultResponse, GoalId, GoalInfo,
    GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time as RosTime;
use ros2_client::service::RmwRequestId;
use serde::{Deserialize, Serialize};

/// Finished goals whose results are kept for late result requests.
pub const KEEP_FINISHED: usize = 32;

/// One goal and where it stands.
#[derive(Clone, Debug)]
struct Goal {
    info: GoalInfo,
    status: GoalStatusEnum,
    goal: ScanGoal,
    result: Option<ScanResult>,
}

fn terminal(s: GoalStatusEnum) -> bool {
    matches!(
        s,
        GoalStatusEnum::Succeeded | GoalStatusEnum::Canceled | GoalStatusEnum::Aborted
    )
}

/// A `get_result` reply to send: the request it answers, and the response.
pub type ResultReply<Req> = (Req, GetResultResponse<ScanResult>);

/// Goals of the `~/scan` action. `Req` is the id of a result request (ros2-client's
/// `RmwRequestId` on DDS, anything in tests).
#[derive(Debug)]
pub struct ScanGoals<Req> {
    goals: VecDeque<Goal>,
    waiting: Vec<(Req, GoalId)>,
    changed: bool,
}

impl<Req> Default for ScanGoals<Req> {
    fn default() -> Self {
        ScanGoals {
            goals: VecDeque::new(),
            waiting: Vec::new(),
            changed: false,
        }
    }
}

impl<Req> ScanGoals<Req> {
    /// A goal arrives at `now`; `admit` is the capture's decision (`Err` says why
    /// not). Accepted goals wait for [`ScanGoals::start_next`].
    pub fn on_goal(
        &mut self,
        id: GoalId,
        goal: ScanGoal,
        now: RosTime,
        admit: Result<(), String>,
    ) -> (SendGoalResponse, Result<(), String>) {
        let admit = if self.goals.iter().any(|g| g.info.goal_id == id) {
            Err("a goal with this id exists".to_string())
        } else {
            admit
        };
        if admit.is_ok() {
            self.goals.push_back(Goal {
                info: GoalInfo {
                    goal_id: id,
                    stamp: now,
                },
                status: GoalStatusEnum::Accepted,
                goal,
                result: None,
            });
            self.changed = true;
            self.trim();
        }
        (
            SendGoalResponse {
                accepted: admit.is_ok(),
                stamp: now,
            },
            admit,
        )
    }

    /// Whether an accepted goal waits for its scan.
    pub fn pending(&self) -> bool {
        self.goals
            .iter()
            .any(|g| g.status == GoalStatusEnum::Accepted)
    }

    /// The goal whose scan runs (EXECUTING or CANCELING).
    pub fn executing(&self) -> Option<GoalId> {
        self.goals
            .iter()
            .find(|g| {
                matches!(
                    g.status,
                    GoalStatusEnum::Executing | GoalStatusEnum::Canceling
                )
            })
            .map(|g| g.info.goal_id)
    }

    /// Marks the oldest accepted goal EXECUTING (none while one executes) and
    /// gives it out.
    pub fn start_next(&mut self) -> Option<(GoalId, ScanGoal)> {
        if self.executing().is_some() {
            return None;
        }
        let g = self
            .goals
            .iter_mut()
            .find(|g| g.status == GoalStatusEnum::Accepted)?;
        g.status = GoalStatusEnum::Executing;
        self.changed = true;
        Some((g.info.goal_id, g.goal.clone()))
    }

    /// Whether a cancel request reached the executing goal (its scan must stop).
    pub fn cancel_requested(&self) -> bool {
        self.goals
            .iter()
            .any(|g| g.status == GoalStatusEnum::Canceling)
    }

    /// A cancel request, with ROS 2's policy: goal id zero and stamp zero cancel
    /// every goal; a non-zero stamp also cancels every goal accepted at or before
    /// it. Accepted goals end CANCELED at once (replies returned), the executing
    /// one goes to CANCELING until [`ScanGoals::finish`].
    pub fn on_cancel(&mut self, target: &GoalInfo) -> (CancelGoalResponse, Vec<ResultReply<Req>>) {
        let by_stamp = target.stamp.to_nanos() != 0;
        let all = target.goal_id == GoalId::ZERO && !by_stamp;
        let picked = |g: &Goal| {
            all || (target.goal_id != GoalId::ZERO && g.info.goal_id == target.goal_id)
                || (by_stamp && g.info.stamp.to_nanos() <= target.stamp.to_nanos())
        };
        let mut canceling = Vec::new();
        let mut ended = Vec::new();
        let mut any_terminal = false;
        for g in self.goals.iter_mut().filter(|g| picked(g)) {
            match g.status {
                GoalStatusEnum::Accepted => {
                    g.status = GoalStatusEnum::Canceled;
                    g.result = Some(ScanResult {
                        message: "canceled before its scan started".into(),
                        ..ScanResult::default()
                    });
                    ended.push(g.info.goal_id);
                    canceling.push(g.info.clone());
                }
                GoalStatusEnum::Executing => {
                    g.status = GoalStatusEnum::Canceling;
                    canceling.push(g.info.clone());
                }
                GoalStatusEnum::Canceling => canceling.push(g.info.clone()),
                _ => any_terminal = true,
            }
        }
        let return_code = if !canceling.is_empty() {
            CancelGoalResponseEnum::None
        } else if any_terminal {
            CancelGoalResponseEnum::GoalTerminated
        } else if all || by_stamp {
            // Nothing to cancel is not an error for "cancel all"; ROS 2 answers
            // with an empty list too.
            CancelGoalResponseEnum::None
        } else {
            CancelGoalResponseEnum::UnknownGoal
        };
        if !canceling.is_empty() {
            self.changed = true;
        }
        let replies = ended
            .into_iter()
            .flat_map(|id| self.answer_waiting(id))
            .collect();
        (
            CancelGoalResponse {
                return_code,
                goals_canceling: canceling,
            },
            replies,
        )
    }

    /// A result request: answered now when the goal has ended or is unknown
    /// (status UNKNOWN, as rclcpp does), else kept until it ends.
    pub fn on_result_request(&mut self, req: Req, id: GoalId) -> Option<ResultReply<Req>> {
        match self.goals.iter().find(|g| g.info.goal_id == id) {
            None => Some((
                req,
                GetResultResponse {
                    status: GoalStatusEnum::Unknown,
                    result: ScanResult::default(),
                },
            )),
            Some(g) if terminal(g.status) => Some((
                req,
                GetResultResponse {
                    status: g.status,
                    result: g.result.clone().unwrap_or_default(),
                },
            )),
            Some(_) => {
                self.waiting.push((req, id));
                None
            }
        }
    }

    /// Ends a goal with `status` (SUCCEEDED, ABORTED; a goal in CANCELING ends
    /// CANCELED whatever is passed) and its result; the result requests waiting
    /// for it are returned.
    pub fn finish(
        &mut self,
        id: GoalId,
        status: GoalStatusEnum,
        result: ScanResult,
    ) -> Vec<ResultReply<Req>> {
        let Some(g) = self.goals.iter_mut().find(|g| g.info.goal_id == id) else {
            return Vec::new();
        };
        if terminal(g.status) {
            return Vec::new();
        }
        g.status = if g.status == GoalStatusEnum::Canceling {
            GoalStatusEnum::Canceled
        } else {
            status
        };
        g.result = Some(result);
        self.changed = true;
        let r = self.answer_waiting(id);
        self.trim();
        r
    }

    /// Status of a goal, if known.
    pub fn status(&self, id: GoalId) -> Option<GoalStatusEnum> {
        self.goals
            .iter()
            .find(|g| g.info.goal_id == id)
            .map(|g| g.status)
    }

    /// Every known goal's status (the `_action/status` message).
    pub fn status_array(&self) -> GoalStatusArray {
        GoalStatusArray {
            status_list: self
                .goals
                .iter()
                .map(|g| GoalStatus {
                    goal_info: g.info.clone(),
                    status: g.status,
                })
                .collect(),
        }
    }

    /// Whether statuses changed since the last call (publish the array then).
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    fn answer_waiting(&mut self, id: GoalId) -> Vec<ResultReply<Req>> {
        let Some(g) = self.goals.iter().find(|g| g.info.goal_id == id) else {
            return Vec::new();
        };
        let (status, result) = (g.status, g.result.clone().unwrap_or_default());
        let (now, keep): (Vec<_>, Vec<_>) = std::mem::take(&mut self.waiting)
            .into_iter()
            .partition(|(_, gid)| *gid == id);
        self.waiting = keep;
        now.into_iter()
            .map(|(req, _)| {
                (
                    req,
                    GetResultResponse {
                        status,
                        result: result.clone(),
                    },
                )
            })
            .collect()
    }

    /// Forgets the oldest finished goals beyond [`KEEP_FINISHED`].
    fn trim(&mut self) {
        while self.goals.iter().filter(|g| terminal(g.status)).count() > KEEP_FINISHED {
            if let Some(i) = self.goals.iter().position(|g| terminal(g.status)) {
                self.goals.remove(i);
            }
        }
    }
}

/// `CancelGoalRequest`'s field is private in ros2-client 0.12; the request is read
/// through this mirror of its serialised form (same fields, same order).
#[derive(Serialize, Deserialize)]
struct CancelMirror {
    goal_info: GoalInfo,
}

/// The goal a cancel request names (`GoalInfo` with zero id / zero stamp for
/// "all").
pub fn cancel_target(req: &CancelGoalRequest) -> Result<GoalInfo, String> {
    let v = serde_json::to_value(req).map_err(|e| e.to_string())?;
    let m: CancelMirror = serde_json::from_value(v).map_err(|e| e.to_string())?;
    Ok(m.goal_info)
}

/// The ros2-client action server type of `~/scan`.
pub type ScanServer = ActionServer<ScanGoal, ScanResult, ScanFeedback>;

/// `~/scan` on DDS: the server and its goal book. The capture loop calls
/// [`ScanActionPort::poll`] at every step.
pub struct ScanActionPort {
    server: ScanServer,
    pub goals: ScanGoals<RmwRequestId>,
    node: String,
}

impl ScanActionPort {
    pub fn new(server: ScanServer, node: &str) -> ScanActionPort {
        ScanActionPort {
            server,
            goals: ScanGoals::default(),
            node: node.to_string(),
        }
    }

    fn warn(&self, what: &str, e: impl std::fmt::Debug) {
        eprintln!("[{}] warning: ~/scan {what}: {e:?}", self.node);
    }

    /// Answers pending goal, cancel and result requests; `admit` decides on each
    /// new goal (the capture's state), `now` stamps acceptances.
    pub fn poll(&mut self, now: RosTime, mut admit: impl FnMut(&ScanGoal) -> Result<(), String>) {
        for (rid, req) in self.waiting("goal", || self.server.receive_goal()) {
            let decision = if self.goals.pending() || self.goals.executing().is_some() {
                Err("another ~/scan goal is pending or running".to_string())
            } else {
                admit(&req.goal)
            };
            let (resp, why) = self.goals.on_goal(req.goal_id, req.goal, now, decision);
            match &why {
                Ok(()) => eprintln!("[{}] ~/scan: goal {:?} accepted", self.node, req.goal_id),
                Err(w) => eprintln!(
                    "[{}] ~/scan: goal {:?} rejected: {w}",
                    self.node, req.goal_id
                ),
            }
            if let Err(e) = self.server.send_goal_response(rid, resp) {
                self.warn("goal response not sent", e);
            }
        }
        for (rid, req) in self.waiting("cancel", || self.server.receive_cancel_request()) {
            let (resp, replies) = match cancel_target(&req) {
                Ok(target) => self.goals.on_cancel(&target),
                Err(e) => {
                    self.warn("cancel request unreadable", e);
                    (
                        CancelGoalResponse {
                            return_code: CancelGoalResponseEnum::Rejected,
                            goals_canceling: Vec::new(),
                        },
                        Vec::new(),
                    )
                }
            };
            eprintln!(
                "[{}] ~/scan: cancel request: {} goal(s) canceling",
                self.node,
                resp.goals_canceling.len()
            );
            if let Err(e) = self.server.send_cancel_response(rid, resp) {
                self.warn("cancel response not sent", e);
            }
            self.send_results(replies);
        }
        for (rid, req) in self.waiting("result", || self.server.receive_result_request()) {
            if let Some(r) = self.goals.on_result_request(rid, req.goal_id) {
                self.send_results(vec![r]);
            }
        }
        self.publish_statuses();
    }

    /// The requests waiting on one of the action's services, in arrival order;
    /// reading stops at the first unreadable one (warned about).
    fn waiting<T>(
        &self,
        what: &str,
        mut receive: impl FnMut() -> ros2_client::ReadResult<Option<(RmwRequestId, T)>>,
    ) -> Vec<(RmwRequestId, T)> {
        let mut out = Vec::new();
        loop {
            match receive() {
                Ok(Some(r)) => out.push(r),
                Ok(None) => return out,
                Err(e) => {
                    self.warn(&format!("{what} request unreadable"), e);
                    return out;
                }
            }
        }
    }

    /// Feedback of the executing goal.
    pub fn feedback(&self, id: GoalId, fb: ScanFeedback) {
        if let Err(e) = self.server.send_feedback(id, fb) {
            self.warn("feedback not published", e);
        }
    }

    /// Ends a goal and answers the result requests waiting for it.
    pub fn finish(&mut self, id: GoalId, status: GoalStatusEnum, result: ScanResult) {
        let replies = self.goals.finish(id, status, result);
        self.send_results(replies);
        self.publish_statuses();
    }

    fn send_results(&self, replies: Vec<ResultReply<RmwRequestId>>) {
        for (rid, resp) in replies {
            if let Err(e) = self.server.send_result(rid, resp) {
                self.warn("result not sent", e);
            }
        }
    }

    fn publish_statuses(&mut self) {
        if self.goals.take_changed() {
            if let Err(e) = self.server.send_goal_statuses(self.goals.status_array()) {
                self.warn("status not published", e);
            }
        }
    }
}
