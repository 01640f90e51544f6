#![allow(clippy::unwrap_used, clippy::expect_used)]
//! RIHS01 type hashes (REP 2011) of every type of the crate, against two
//! independent sources:
//!
//! - rosbags (`Typestore.hash_rihs01`, its own implementation of the algorithm,
//!   run here through `tests/peers/type_hashes.py`): once on our schemas (every
//!   type, `linematch_msgs` and the action parts included, plus a synthetic type
//!   with the field kinds our types lack), once on rosbags' bundled ROS 2 Jazzy
//!   store for the standard types (its own copies of their definitions);
//! - the hashes rosidl itself generated for the standard types a published
//!   package uses ([`PUBLISHED`]).
//!
//! The rosbags part needs the Python of the peers venv in `LINEMATCH_PEERS_PYTHON`
//! (scripts/test.sh sets it); without it that test prints a SKIPPED line and
//! passes, except under CI (`CI` set), where that is a failure.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use msgs::builtin_interfaces::Time;
use msgs::type_description::{describe, field_type};
use msgs::type_hash::{hash_description, type_hash};
use msgs::{all_definitions, ros2msg_schema, MessageDefinition, RosMessage};

/// A type with the field kinds none of the crate's types has: bounded strings,
/// arrays and bounded sequences of them, arrays and sequences of nested types,
/// `wstring`-free (rosbags does not support it), default values and a comment.
static KINDS: MessageDefinition = MessageDefinition {
    package: "linematch_test",
    interface: "msg",
    name: "Kinds",
    type_name: "linematch_test/msg/Kinds",
    schema_name: "linematch_test/Kinds",
    text: "int8 SMALL=-3\n\
           string NAME=\"x\"\n\
           int8 a\n\
           int16 b 7\n\
           uint16 c\n\
           int64 d\n\
           uint64 e\n\
           byte f\n\
           string<=12 g\n\
           string<=5[3] h\n\
           string<=5[<=4] i\n\
           float32[<=8] j   # a comment\n\
           uint8[16] k\n\
           builtin_interfaces/Time[2] l\n\
           builtin_interfaces/Time[<=3] m\n\
           bool[] n\n",
    dependencies: &[Time::DEFINITION],
};

/// Our definitions with the synthetic one.
fn definitions() -> Vec<&'static MessageDefinition> {
    let mut all = all_definitions();
    all.push(&KINDS);
    all
}

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(
        testenv::PEERS,
        "the type hashes are not compared with rosbags",
    )
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/type_hashes.py")
}

/// `type name -> (rosbags on our schema, rosbags' Jazzy store or "-")`.
fn rosbags_hashes(
    py: &std::path::Path,
    defs: &[&MessageDefinition],
) -> BTreeMap<String, (String, String)> {
    let mut input = String::new();
    for d in defs {
        input.push_str(&format!("%%%% {}\n", d.type_name));
        input.push_str(&ros2msg_schema(d));
    }
    let mut child = Command::new(py)
        .arg(script())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", py.display()));
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "tests/peers/type_hashes.py: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut out = BTreeMap::new();
    for line in String::from_utf8(o.stdout).unwrap().lines() {
        let cols: Vec<&str> = line.split('\t').collect();
        assert_eq!(cols.len(), 3, "line `{line}`");
        out.insert(
            cols[0].to_string(),
            (cols[1].to_string(), cols[2].to_string()),
        );
    }
    out
}

#[test]
fn every_type_hashes_as_rosbags_computes_it() {
    let Some(py) = peers_python() else {
        return;
    };
    let defs = definitions();
    let theirs = rosbags_hashes(&py, &defs);
    assert_eq!(theirs.len(), defs.len(), "one line per type: {theirs:?}");
    let mut standard = 0;
    for d in &defs {
        let ours = type_hash(d).unwrap().to_string();
        let (from_schema, from_jazzy) = &theirs[d.type_name];
        assert_eq!(&ours, from_schema, "{}: rosbags on our schema", d.type_name);
        // rosbags' Jazzy store has every standard package of ours but std_srvs,
        // and messages only (not lifecycle_msgs' service parts).
        let standard_type = !matches!(d.package, "linematch_msgs" | "linematch_test" | "std_srvs")
            && d.interface == "msg";
        if standard_type {
            assert_eq!(&ours, from_jazzy, "{}: rosbags' Jazzy store", d.type_name);
            standard += 1;
        } else {
            assert_eq!(from_jazzy, "-", "{} is not a Jazzy type", d.type_name);
        }
        eprintln!("{} {ours}", d.type_name);
    }
    // 25 before rosgraph_msgs/msg/Clock (/clock of bag_player, issue 16) came,
    // 26 before lifecycle_msgs' State, Transition, TransitionDescription and
    // TransitionEvent (managed nodes, issue 16).
    assert_eq!(standard, 30, "standard types compared with the Jazzy store");
    for t in [
        "lifecycle_msgs/msg/State",
        "lifecycle_msgs/msg/TransitionEvent",
    ] {
        assert_ne!(theirs[t].1, "-", "{t} is in rosbags' Jazzy store");
    }
    let clock = "rosgraph_msgs/msg/Clock";
    assert_ne!(theirs[clock].1, "-", "{clock} is in rosbags' Jazzy store");
}

/// RIHS01 hashes that rosidl (`rosidl_generator_c`, `idl__description.c.em`)
/// wrote as the `…__EXPECTED_HASH` of the installed ROS 2 packages a message of
/// rtabmap_msgs uses: github.com/Zuhaib-Saadat/fyp-ros2 at 813e48065e5c, file
/// `build/rtabmap_msgs/rosidl_generator_c/rtabmap_msgs/msg/detail/node__description.c`
/// (the 32 bytes of each `{1, {0x.., …}}` written as hex).
const PUBLISHED: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        "b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    ),
    (
        "geometry_msgs/msg/Point",
        "6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    ),
    (
        "geometry_msgs/msg/Pose",
        "d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    ),
    (
        "geometry_msgs/msg/Transform",
        "beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
    ),
    (
        "geometry_msgs/msg/Vector3",
        "cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    ),
    (
        "sensor_msgs/msg/CameraInfo",
        "b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
    ),
    (
        "sensor_msgs/msg/Image",
        "d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        "9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5",
    ),
    (
        "sensor_msgs/msg/PointField",
        "5c6a4750728c2bcfbbf7037225b20b02d4429634732146b742dee1726637ef01",
    ),
    (
        "sensor_msgs/msg/RegionOfInterest",
        "ad16bcba5f9131dcdba6fbded19f726f5440e3c513b4fb586dd3027eeed8abb1",
    ),
    (
        "std_msgs/msg/Header",
        "f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    ),
];

#[test]
fn standard_types_hash_as_rosidl_generated_them() {
    assert_hashes_are(&all_definitions(), PUBLISHED);
}

/// RIHS01 hashes rosidl (`rosidl_generator_c`, `idl__description.c.em`) generated
/// for lifecycle_msgs, messages and service parts: micro-ROS's generated sources
/// in github.com/hpmicro/hpm_sdk at a52d08d1e9d2, files
/// `middleware/microros/kilted/include/lifecycle_msgs/lifecycle_msgs/{msg,srv}/detail/*__description.c`
/// (Kilted; lifecycle_msgs is the same in Jazzy, whose store in rosbags agrees
/// for the messages above).
const PUBLISHED_LIFECYCLE: &[(&str, &str)] = &[
    (
        "lifecycle_msgs/msg/State",
        "dd2d02b82f3ebc858e53c431b1e6e91f3ffc71436fc81d0715214ac6ee2107a0",
    ),
    (
        "lifecycle_msgs/msg/Transition",
        "c65d7b31ea134cba4f54fc867b817979be799f7452035cd35fac9b7421fb3424",
    ),
    (
        "lifecycle_msgs/msg/TransitionEvent",
        "d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38",
    ),
    (
        "lifecycle_msgs/srv/ChangeState_Request",
        "d74c6f524e14cade7b67e7297190360ed749264af300524fc1456f27cc2a553a",
    ),
    (
        "lifecycle_msgs/srv/ChangeState_Response",
        "e1ddfed0271fefe63767aa71561926e4d9eac0f1ddf9e71a8873eb46b36deac2",
    ),
    (
        "lifecycle_msgs/srv/GetState_Request",
        "77a9c844e7975f15bc2221e8bbebafc4d118afb78c7f7071eef91f83f940f2f6",
    ),
    (
        "lifecycle_msgs/srv/GetState_Response",
        "fe249babab472e42cb5653b5d6a6b0c42a003b0fdfb84851aea3fde08760b4f5",
    ),
];

/// Asserts that each `(type name, hex)` of `published` names one of `defs` whose
/// hash is `RIHS01_<hex>`.
fn assert_hashes_are(defs: &[&MessageDefinition], published: &[(&str, &str)]) {
    for (name, hex) in published {
        let d = defs
            .iter()
            .find(|d| d.type_name == *name)
            .unwrap_or_else(|| panic!("{name} is not a definition here"));
        assert_eq!(
            type_hash(d).unwrap().to_string(),
            format!("RIHS01_{hex}"),
            "{name}"
        );
    }
}

#[test]
fn lifecycle_msgs_hash_as_rosidl_generated_them() {
    assert_hashes_are(&all_definitions(), PUBLISHED_LIFECYCLE);
}

#[test]
fn field_kinds_get_the_type_ids_of_field_type_msg() {
    let d = describe(&KINDS).unwrap();
    let got: Vec<(&str, u8, u64, u64, &str)> = d
        .type_description
        .fields
        .iter()
        .map(|f| {
            let t = &f.field_type;
            (
                f.name.as_str(),
                t.type_id,
                t.capacity,
                t.string_capacity,
                t.nested_type_name.as_str(),
            )
        })
        .collect();
    // Ids as named in type_description_interfaces/msg/FieldType.msg, e.g.
    // FIELD_TYPE_BOUNDED_STRING_ARRAY = 69, FIELD_TYPE_NESTED_TYPE_BOUNDED_SEQUENCE = 97.
    let time = "builtin_interfaces/msg/Time";
    assert_eq!(
        got,
        vec![
            ("a", 2, 0, 0, ""),
            ("b", 4, 0, 0, ""),
            ("c", 5, 0, 0, ""),
            ("d", 8, 0, 0, ""),
            ("e", 9, 0, 0, ""),
            ("f", 16, 0, 0, ""),
            ("g", 21, 0, 12, ""),
            ("h", 69, 3, 5, ""),
            ("i", 117, 4, 5, ""),
            ("j", 106, 8, 0, ""),
            ("k", 51, 16, 0, ""),
            ("l", 49, 2, 0, time),
            ("m", 97, 3, 0, time),
            ("n", 159, 0, 0, ""),
        ]
    );
    assert_eq!(field_type::BOUNDED_STRING + field_type::ARRAY_OFFSET, 69);
    assert_eq!(d.referenced_type_descriptions.len(), 1);
    assert_eq!(d.referenced_type_descriptions[0].type_name, time);
}

/// A definition of `text` with Time as its one dependency.
fn adhoc(text: &'static str) -> &'static MessageDefinition {
    Box::leak(Box::new(MessageDefinition {
        package: "linematch_test",
        interface: "msg",
        name: "Adhoc",
        type_name: "linematch_test/msg/Adhoc",
        schema_name: "linematch_test/Adhoc",
        text,
        dependencies: &[Time::DEFINITION],
    }))
}

#[test]
fn constants_defaults_and_comments_do_not_change_the_hash_fields_do() {
    let h = |t: &'static str| type_hash(adhoc(t)).unwrap();
    let plain = h("int32 a\nbuiltin_interfaces/Time t\n");
    assert_eq!(
        plain,
        h("# c\nint32 A=1\nint32 B = 2\nint32 a 5  # x\n\nbuiltin_interfaces/Time t\n")
    );
    assert_ne!(plain, h("int64 a\nbuiltin_interfaces/Time t\n"));
    assert_ne!(plain, h("int32 b\nbuiltin_interfaces/Time t\n"));
    assert_ne!(plain, h("builtin_interfaces/Time t\nint32 a\n"));
    assert_ne!(plain, h("int32 a\nbuiltin_interfaces/Time[] t\n"));
    // A hash of the description equals the hash of the definition.
    assert_eq!(
        plain,
        hash_description(&describe(adhoc("int32 a\nbuiltin_interfaces/Time t\n")).unwrap())
    );
}

#[test]
fn an_empty_structure_is_described_with_its_placeholder_field() {
    let d = describe(msgs::std_srvs::TriggerRequest::DEFINITION).unwrap();
    let f = &d.type_description.fields;
    assert_eq!(f.len(), 1);
    assert_eq!(f[0].name, "structure_needs_at_least_one_member");
    assert_eq!(f[0].field_type.type_id, field_type::UINT8);
}

#[test]
fn an_unknown_nested_type_is_an_error_naming_it() {
    let e = describe(adhoc("geometry_msgs/Point p\n")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("linematch_test/msg/Adhoc") && msg.contains("geometry_msgs/Point"),
        "{msg}"
    );
    // A bare name is a type of the same package (rosidl: no special case), so
    // `Time` here is linematch_test/msg/Time, not a dependency.
    assert!(describe(adhoc("Time t\n")).is_err());
    assert!(describe(adhoc("int32[x] a\n")).is_err());
    assert!(describe(adhoc("int32\n")).is_err());
}

#[test]
fn every_type_of_the_crate_has_a_distinct_hash() {
    let mut seen = BTreeMap::new();
    for d in all_definitions() {
        let h = type_hash(d).unwrap();
        if let Some(other) = seen.insert(h, d.type_name) {
            panic!("{} and {other} share {h}", d.type_name);
        }
    }
    // Through the trait as well.
    assert_eq!(
        Time::type_hash().unwrap(),
        type_hash(Time::DEFINITION).unwrap()
    );
}

/// RIHS01 hashes rosidl generated for the types an action and a service put on
/// their endpoints (the request and response messages; for an action also the
/// feedback message, `action_msgs/msg/GoalStatusArray` and the `CancelGoal`
/// service's parts): micro-ROS's generated sources in github.com/hpmicro/hpm_sdk
/// at a52d08d1e9d2, files `middleware/microros/kilted/include/{std_srvs,action_msgs,
/// unique_identifier_msgs,example_interfaces}/…/detail/*__description.c` (the
/// 32 bytes of each `{1, {0x.., …}}` as hex; Kilted, and these types are the
/// same in Jazzy).
const PUBLISHED_SERVICE_AND_ACTION_PARTS: &[(&str, &str)] = &[
    (
        "std_srvs/srv/Trigger_Request",
        "d010825374ce8918e72bfd826c82603e60f45419e932ea976f807b74a863a199",
    ),
    (
        "std_srvs/srv/Trigger_Response",
        "2d946c21e2fc3f1e9ca6986a8191d85fcc70097a8bb7771a053564bc47009cdf",
    ),
    (
        "unique_identifier_msgs/msg/UUID",
        "1b8e8aca958cbea28fe6ef60bf6c19b683c97a9ef60bb34752067d0f2f7ab437",
    ),
    (
        "action_msgs/msg/GoalInfo",
        "6398fe763154554353930716b225947f93b672f0fb2e49fdd01bb7a7e37933e9",
    ),
    (
        "action_msgs/msg/GoalStatus",
        "32f4cfd717735d17657e1178f24431c1ce996c878c515230f6c5b3476819dbb9",
    ),
    (
        "action_msgs/msg/GoalStatusArray",
        "6c1684b00f177d37438febe6e709fc4e2b0d4248dca4854946f9ed8b30cda83e",
    ),
    (
        "action_msgs/srv/CancelGoal_Request",
        "3d3c84653c1f96918086887e1dcb236faec88b81a5b14fd4cf4840065bcdf8af",
    ),
    (
        "action_msgs/srv/CancelGoal_Response",
        "35e682cf3f510e83c70a82a4aac888496dedee56773bf9d8e5e0aa81f9e1c960",
    ),
    (
        "example_interfaces/action/Fibonacci_Goal",
        "226cb437e4355dcd3e914f930382a3b0cc1da81545bd319ed554e95a03255f51",
    ),
    (
        "example_interfaces/action/Fibonacci_SendGoal_Request",
        "3d088942b413247db536576f0286768c6be8fcd5d0c9a5d544f359fba090a238",
    ),
    (
        "example_interfaces/action/Fibonacci_SendGoal_Response",
        "d8c07bb3d5b766fe4b43159c9a5222af5214e2fcc29229b991d826166c512be1",
    ),
    (
        "example_interfaces/action/Fibonacci_GetResult_Request",
        "c8a4f5e7d13b81286ee1043e2ecd084281cecf1ff06aaa799464f5f15479f003",
    ),
    (
        "example_interfaces/action/Fibonacci_GetResult_Response",
        "6021dc98ab9b4bbe395e48aa4de81ee5f68eb570f88358affcc648146668b24f",
    ),
    (
        "example_interfaces/action/Fibonacci_FeedbackMessage",
        "c1de71afd52e49a89c53d8262366884185bc0a02f78ce051c4e46b0a7fe59bb2",
    ),
];

/// `example_interfaces/action/Fibonacci` (`int32 order` --- `int32[] sequence`
/// --- `int32[] sequence`), to check `action_parts!` on an action whose parts
/// rosidl generated.
static FIBONACCI_GOAL: MessageDefinition = MessageDefinition {
    package: "example_interfaces",
    interface: "action",
    name: "Fibonacci_Goal",
    type_name: "example_interfaces/action/Fibonacci_Goal",
    schema_name: "example_interfaces/Fibonacci_Goal",
    text: "int32 order\n",
    dependencies: &[],
};
static FIBONACCI_RESULT: MessageDefinition = MessageDefinition {
    package: "example_interfaces",
    interface: "action",
    name: "Fibonacci_Result",
    type_name: "example_interfaces/action/Fibonacci_Result",
    schema_name: "example_interfaces/Fibonacci_Result",
    text: "int32[] sequence\n",
    dependencies: &[],
};
static FIBONACCI_FEEDBACK: MessageDefinition = MessageDefinition {
    package: "example_interfaces",
    interface: "action",
    name: "Fibonacci_Feedback",
    type_name: "example_interfaces/action/Fibonacci_Feedback",
    schema_name: "example_interfaces/Fibonacci_Feedback",
    text: "int32[] sequence\n",
    dependencies: &[],
};
static FIBONACCI_PARTS: msgs::action_msgs::ActionParts = msgs::action_parts!(
    "example_interfaces",
    "Fibonacci",
    &FIBONACCI_GOAL,
    &FIBONACCI_RESULT,
    &FIBONACCI_FEEDBACK
);

#[test]
fn service_and_action_parts_hash_as_rosidl_generated_them() {
    let mut defs = all_definitions();
    defs.extend(msgs::action_msgs::definitions());
    defs.push(&FIBONACCI_GOAL);
    defs.extend(FIBONACCI_PARTS.all());
    assert_hashes_are(&defs, PUBLISHED_SERVICE_AND_ACTION_PARTS);
}

/// The Scan action's parts are built by the same macro as Fibonacci's, which
/// the test above checks; here: they name the Scan action's own types.
#[test]
fn the_scan_actions_parts_nest_its_goal_result_and_feedback() {
    let parts = &msgs::action_msgs::SCAN_PARTS;
    let nested = |d: &MessageDefinition| -> Vec<String> {
        describe(d)
            .unwrap()
            .type_description
            .fields
            .iter()
            .map(|f| f.field_type.nested_type_name.clone())
            .collect()
    };
    assert_eq!(
        nested(&parts.send_goal_request),
        [
            "unique_identifier_msgs/msg/UUID",
            "linematch_msgs/action/Scan_Goal"
        ]
    );
    assert_eq!(
        nested(&parts.get_result_response),
        ["", "linematch_msgs/action/Scan_Result"]
    );
    assert_eq!(
        nested(&parts.feedback_message),
        [
            "unique_identifier_msgs/msg/UUID",
            "linematch_msgs/action/Scan_Feedback"
        ]
    );
}

/// The rcl_interfaces messages (parameter services, `/parameter_events`,
/// `/rosout`) against rosbags' own ROS 2 Jazzy definitions of them (its bundled
/// store), and rosbags on our schemas of every rcl_interfaces definition.
#[test]
fn rcl_interfaces_hash_as_rosbags_jazzy_store_has_them() {
    let Some(py) = peers_python() else {
        return;
    };
    let defs = msgs::rcl_interfaces::definitions();
    let theirs = rosbags_hashes(&py, &defs);
    let mut in_store = 0;
    for d in &defs {
        let ours = type_hash(d).unwrap().to_string();
        let (from_schema, from_jazzy) = &theirs[d.type_name];
        assert_eq!(&ours, from_schema, "{}: rosbags on our schema", d.type_name);
        if d.interface == "msg" {
            assert_eq!(&ours, from_jazzy, "{}: rosbags' Jazzy store", d.type_name);
            in_store += 1;
        }
    }
    assert_eq!(
        in_store, 9,
        "rcl_interfaces messages compared with the Jazzy store"
    );
}

/// RIHS01 hashes rosidl generated for rcl_interfaces (the parameter services'
/// requests and responses and the messages they use, `ParameterEvent`
/// included): micro-ROS's generated sources in github.com/hpmicro/hpm_sdk at
/// a52d08d1e9d2, files
/// `middleware/microros/kilted/include/rcl_interfaces/rcl_interfaces/{msg,srv}/detail/*__description.c`
/// (Kilted; the messages equal rosbags' Jazzy store, test above).
const PUBLISHED_RCL_INTERFACES: &[(&str, &str)] = &[
    (
        "rcl_interfaces/srv/DescribeParameters_Request",
        "05dd1c2bc87dec2627105c8070d6f9725c781a4f2ab852975bf105462b82b644",
    ),
    (
        "rcl_interfaces/srv/DescribeParameters_Response",
        "ad6747319613c6131589e062e095b469a46cc764f7d0f12a001a49e6cd893995",
    ),
    (
        "rcl_interfaces/srv/GetParameterTypes_Request",
        "87d7ec5ef545d4daa289d500025d31fb2437bc8b8365ca367161c4dac4be33fd",
    ),
    (
        "rcl_interfaces/srv/GetParameterTypes_Response",
        "ac1335dce67c478e669434f6ac2fbff34fcd529580f272d3006785ba8b54e47f",
    ),
    (
        "rcl_interfaces/srv/GetParameters_Request",
        "135a9e1c3d7cebef792f6687d7ddf99949b21a0bd9a320d863a9110a3f5cf4d6",
    ),
    (
        "rcl_interfaces/srv/GetParameters_Response",
        "9fa773b46e39cc5d02db6224d8fd520bb9caeeffc2b27c96c1e59431baba9f2a",
    ),
    (
        "rcl_interfaces/srv/ListParameters_Request",
        "a1b0b5d6b967a5b8ac5bc8563c3ea678f349e312a6a4967227c5a96bc5ce38df",
    ),
    (
        "rcl_interfaces/srv/ListParameters_Response",
        "31b937b82de3612426be79f231e386259f97e8dc843e3f2845288b4bfa296bdd",
    ),
    (
        "rcl_interfaces/srv/SetParametersAtomically_Request",
        "db0bd950ed5ed867a0e90b225e44dea382d762c0762ff3e0ee842190042a59e5",
    ),
    (
        "rcl_interfaces/srv/SetParametersAtomically_Response",
        "31b1a38c5b0b9d893ee24da45f69638f4561c78461d82d52750f429b534502b8",
    ),
    (
        "rcl_interfaces/srv/SetParameters_Request",
        "130d46386b7e84ea9ecf60608a4d83cbe5e5cb7c6cc5b712b7a4e3a6c254e932",
    ),
    (
        "rcl_interfaces/srv/SetParameters_Response",
        "7a0e8140a0b8d98308fa81a5403a766e610af29a239caf54b7553227906fc266",
    ),
    (
        "rcl_interfaces/msg/FloatingPointRange",
        "e6af23a23c177fee5f3075c8b1e435162a9b63c863d78c06017460b49684262d",
    ),
    (
        "rcl_interfaces/msg/IntegerRange",
        "f7b7fdc0f65f07702e099218e13288c3963bcb9345bde78b560e6cd19800fc5a",
    ),
    (
        "rcl_interfaces/msg/ListParametersResult",
        "237ae3428413dcbcfb452b510c42355f3a2b021dc091afa3e18526d57022f1cd",
    ),
    (
        "rcl_interfaces/msg/Parameter",
        "ddfe6442cffc462317adb5c92536a7b6dd55858c5c3e1e328165a6b73c2831af",
    ),
    (
        "rcl_interfaces/msg/ParameterDescriptor",
        "52175dbfda6c51153101d33d2a9da05743f66f02d5ab2ca9ec4709b46b73d704",
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        "043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
    ),
    (
        "rcl_interfaces/msg/ParameterValue",
        "115fc089a387e23c7ecd3525c9189c379109119d6ab82e8dfbde0fdf6a7f9b68",
    ),
    (
        "rcl_interfaces/msg/SetParametersResult",
        "cfcc0fb0371ee5159b403960ef4300f8f9d2f1fd6117c8666b7f9654d528a9b1",
    ),
];

#[test]
fn rcl_interfaces_hash_as_rosidl_generated_them() {
    let defs = msgs::rcl_interfaces::definitions();
    assert_eq!(PUBLISHED_RCL_INTERFACES.len(), 21 - 1, "every definition but Log");
    assert_hashes_are(&defs, PUBLISHED_RCL_INTERFACES);
}
