//! `builtin_interfaces`: `Time`, `Duration`.

use serde::{Deserialize, Serialize};

use crate::ros_message;

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch
/// (`nanosec` in `[0, 1e9)`; -1.7 s is `{sec: -2, nanosec: 3e8}`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

/// `builtin_interfaces/msg/Duration`: same layout as [`Time`].
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

/// Splits nanoseconds into (sec, nanosec) with a non-negative fraction, saturating
/// at the range of `i32` seconds.
fn split_nanos(nanos: i64) -> (i32, u32) {
    let sec = nanos.div_euclid(NANOS_PER_SEC);
    let nsec = nanos.rem_euclid(NANOS_PER_SEC);
    if sec > i64::from(i32::MAX) {
        (i32::MAX, 999_999_999)
    } else if sec < i64::from(i32::MIN) {
        (i32::MIN, 0)
    } else {
        (sec as i32, nsec as u32)
    }
}

fn join_nanos(sec: i32, nanosec: u32) -> i64 {
    i64::from(sec) * NANOS_PER_SEC + i64::from(nanosec)
}

impl Time {
    pub const fn new(sec: i32, nanosec: u32) -> Time {
        Time { sec, nanosec }
    }

    /// From nanoseconds since the epoch (saturating outside the `i32` seconds range).
    pub fn from_nanos(nanos: i64) -> Time {
        let (sec, nanosec) = split_nanos(nanos);
        Time { sec, nanosec }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        join_nanos(self.sec, self.nanosec)
    }

    /// The system clock now.
    pub fn now() -> Time {
        Time::from(std::time::SystemTime::now())
    }
}

impl From<std::time::SystemTime> for Time {
    fn from(t: std::time::SystemTime) -> Time {
        let nanos = match t.duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
            Err(e) => i64::try_from(e.duration().as_nanos()).map_or(i64::MIN, |n| -n),
        };
        Time::from_nanos(nanos)
    }
}

impl Duration {
    pub const fn new(sec: i32, nanosec: u32) -> Duration {
        Duration { sec, nanosec }
    }

    /// From signed nanoseconds (saturating outside the `i32` seconds range).
    pub fn from_nanos(nanos: i64) -> Duration {
        let (sec, nanosec) = split_nanos(nanos);
        Duration { sec, nanosec }
    }

    /// Signed nanoseconds.
    pub fn to_nanos(&self) -> i64 {
        join_nanos(self.sec, self.nanosec)
    }
}

impl From<std::time::Duration> for Duration {
    fn from(d: std::time::Duration) -> Duration {
        Duration::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
    }
}

#[cfg(feature = "ros2-client")]
mod ros2_client_conversions {
    use super::{Duration, Time};

    impl From<ros2_client::ROSTime> for Time {
        fn from(t: ros2_client::ROSTime) -> Time {
            Time::from_nanos(t.to_nanos())
        }
    }

    impl From<Time> for ros2_client::ROSTime {
        fn from(t: Time) -> ros2_client::ROSTime {
            ros2_client::ROSTime::from_nanos(t.to_nanos())
        }
    }

    impl From<ros2_client::builtin_interfaces::Time> for Time {
        fn from(t: ros2_client::builtin_interfaces::Time) -> Time {
            Time::from_nanos(t.to_nanos())
        }
    }

    impl From<Time> for ros2_client::builtin_interfaces::Time {
        fn from(t: Time) -> ros2_client::builtin_interfaces::Time {
            ros2_client::builtin_interfaces::Time::from_nanos(t.to_nanos())
        }
    }

    impl From<Duration> for ros2_client::builtin_interfaces::Duration {
        fn from(d: Duration) -> ros2_client::builtin_interfaces::Duration {
            ros2_client::builtin_interfaces::Duration::from_nanos(d.to_nanos())
        }
    }
}

ros_message!(
    Time,
    "builtin_interfaces",
    "msg",
    "Time",
    "int32 sec\nuint32 nanosec\n",
    []
);
ros_message!(
    Duration,
    "builtin_interfaces",
    "msg",
    "Duration",
    "int32 sec\nuint32 nanosec\n",
    []
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_times_keep_a_positive_fraction() {
        let t = Time::from_nanos(-1_700_000_000);
        assert_eq!(t, Time::new(-2, 300_000_000));
        assert_eq!(t.to_nanos(), -1_700_000_000);
        assert_eq!(Time::from_nanos(1_700_000_000), Time::new(1, 700_000_000));
    }

    #[test]
    fn out_of_range_saturates() {
        assert_eq!(Time::from_nanos(i64::MAX), Time::new(i32::MAX, 999_999_999));
        assert_eq!(Duration::from_nanos(i64::MIN), Duration::new(i32::MIN, 0));
    }

    #[test]
    fn std_duration_converts() {
        let d = Duration::from(std::time::Duration::from_millis(2500));
        assert_eq!(d, Duration::new(2, 500_000_000));
    }
}
