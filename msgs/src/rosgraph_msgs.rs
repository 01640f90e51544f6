//! `rosgraph_msgs`: `Clock` (what `/clock` carries: the ROS time source of nodes
//! with `use_sim_time`, published by `ros2 bag play --clock` and by our
//! `bag_player` with `clock_hz`).

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::ros_message;

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

ros_message!(
    Clock,
    "rosgraph_msgs",
    "msg",
    "Clock",
    "builtin_interfaces/Time clock\n",
    [Time]
);
