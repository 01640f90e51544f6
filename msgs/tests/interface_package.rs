#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `msgs/` as the ROS 2 interface package `linematch_msgs` (package.xml,
//! CMakeLists.txt, msg/*.msg, action/Scan.action) beside the Rust crate:
//!
//! - the files are the texts the crate serialises against, and the schemas the
//!   committed bags in bags/ carry for those types are built from them byte for byte;
//! - package.xml is well-formed (a small XML reader here, and Python's ElementTree
//!   when the peers venv is there) and a format 3 interface package, and
//!   CMakeLists.txt hands `rosidl_generate_interfaces` every file, no other, with the
//!   packages the messages use;
//! - rosbags' own `.msg` parser (the action split on `---` as rosidl splits it)
//!   reads every file to the field names and types of the Rust structs. The Rust side
//!   of that comparison is derived from the structs themselves: a serde `Serializer`
//!   records each field's name (serde's order, the wire order) and the ROS type its
//!   Rust type serialises as (`u32` → `uint32`, `Header` → `std_msgs/msg/Header`,
//!   `Vec<Metric>` → `linematch_msgs/msg/Metric[]`); the constants come from the
//!   Rust associated constants (`ScanEvent::START`, …).
//!
//! The rosbags part needs the Python of the peers venv in `LINEMATCH_PEERS_PYTHON`
//! (scripts/test.sh sets it); without it the test prints a SKIPPED line and passes,
//! except under CI (`CI` set), where that is a failure.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use msgs::linematch_msgs::{FrameInfo, InspectionVerdict, Scan, ScanEvent};
use msgs::{all_definitions, ros2msg_schema, MessageDefinition, RosAction, RosMessage};
use serde::de::value::Error;
use serde::ser::{self, Impossible, Serialize};

const PACKAGE: &str = "linematch_msgs";

fn pkg_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    let p = pkg_dir().join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `(file name stem, text)` of every `DIR/*.EXT`, sorted by name.
fn files(dir: &str, ext: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(pkg_dir().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .map(|p| {
            (
                p.file_stem().unwrap().to_str().unwrap().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

/// The crate's definitions of `linematch_msgs` of one interface kind.
fn crate_defs(interface: &str) -> Vec<&'static MessageDefinition> {
    all_definitions()
        .into_iter()
        .filter(|d| d.package == PACKAGE && d.interface == interface)
        .collect()
}

/// The other packages the messages use (directly or through a dependency), as
/// package.xml and `rosidl_generate_interfaces` must name them, sorted.
fn used_packages() -> BTreeSet<&'static str> {
    let mut out = BTreeSet::new();
    for d in crate_defs("msg").into_iter().chain(crate_defs("action")) {
        for dep in d.all_dependencies() {
            if dep.package != PACKAGE {
                out.insert(dep.package);
            }
        }
    }
    out
}

/// An action text split as rosidl_adapter's `parse_action_string` splits it: on the
/// lines that are exactly `---`, two of them, each part's lines joined by `\n`.
fn rosidl_action_parts(text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let seps: Vec<usize> = (0..lines.len()).filter(|&i| lines[i] == "---").collect();
    assert_eq!(seps.len(), 2, "an action has two `---` lines");
    vec![
        lines[..seps[0]].join("\n"),
        lines[seps[0] + 1..seps[1]].join("\n"),
        lines[seps[1] + 1..].join("\n"),
    ]
}

/// Since the crate reads the .msg files with `include_str!`, their texts equal the
/// crate's by construction (this test compared them before that, when they were
/// still literals); what can still go wrong is a file with no crate type or a type
/// with no file, and the action's parts, which the crate spells out again.
#[test]
fn msg_and_action_files_are_the_crate_texts() {
    let msg_files = files("msg", "msg");
    let file_names: Vec<&str> = msg_files.iter().map(|(n, _)| n.as_str()).collect();
    let mut crate_names: Vec<&str> = crate_defs("msg").iter().map(|d| d.name).collect();
    crate_names.sort_unstable();
    assert_eq!(
        file_names, crate_names,
        "msg/*.msg against the crate's messages"
    );
    assert_eq!(file_names.len(), 4);
    for (name, text) in &msg_files {
        let def = crate_defs("msg")
            .into_iter()
            .find(|d| d.name == name)
            .unwrap();
        assert_eq!(text, def.text, "msg/{name}.msg");
    }

    let action_files = files("action", "action");
    assert_eq!(action_files.len(), 1);
    let (name, text) = &action_files[0];
    assert_eq!(name, Scan::NAME);
    assert_eq!(text, Scan::ACTION_TEXT, "action/{name}.action");
    let parts = [
        <Scan as RosAction>::Goal::DEFINITION,
        <Scan as RosAction>::Result::DEFINITION,
        <Scan as RosAction>::Feedback::DEFINITION,
    ];
    let mut part_names: Vec<&str> = parts.iter().map(|d| d.name).collect();
    let mut crate_parts: Vec<&str> = crate_defs("action").iter().map(|d| d.name).collect();
    part_names.sort_unstable();
    crate_parts.sort_unstable();
    assert_eq!(crate_parts, part_names);
    let suffixes = ["Goal", "Result", "Feedback"];
    for ((part, def), suffix) in rosidl_action_parts(text).iter().zip(parts).zip(suffixes) {
        assert_eq!(part, def.text.trim_end_matches('\n'), "{}", def.type_name);
        assert_eq!(def.name, format!("{}_{suffix}", Scan::NAME));
    }
}

// ---------------------------------------------------------------------------
// The schemas of the committed bags (bags/*/scan.mcap), read from the MCAP summary
// section by hand (the msgs crate does not depend on the bag crate).

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

fn le_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}
fn le_u32(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}

/// `(name, encoding, data)` of every Schema record (opcode 0x03) in the summary
/// section of an MCAP file.
fn mcap_summary_schemas(path: &Path) -> Vec<(String, String, Vec<u8>)> {
    let b = std::fs::read(path).unwrap();
    assert!(
        b.starts_with(MCAP_MAGIC) && b.ends_with(MCAP_MAGIC),
        "{}: not an MCAP file (a Git LFS pointer?)",
        path.display()
    );
    // Footer: opcode 0x02, length 20, summary_start, summary_offset_start, crc.
    let footer = b.len() - MCAP_MAGIC.len() - 29;
    assert_eq!(b[footer], 0x02, "{}: footer", path.display());
    assert_eq!(le_u64(&b, footer + 1), 20);
    let summary_start = le_u64(&b, footer + 9) as usize;
    let offsets_start = le_u64(&b, footer + 17) as usize;
    assert_ne!(summary_start, 0, "{}: no summary section", path.display());
    let end = if offsets_start != 0 {
        offsets_start
    } else {
        footer
    };
    let mut out = Vec::new();
    let mut at = summary_start;
    while at < end {
        let op = b[at];
        let len = le_u64(&b, at + 1) as usize;
        let c = &b[at + 9..at + 9 + len];
        if op == 0x03 {
            let mut p = 2; // schema id
            let string = |p: &mut usize| {
                let n = le_u32(c, *p);
                let s = c[*p + 4..*p + 4 + n].to_vec();
                *p += 4 + n;
                s
            };
            let name = String::from_utf8(string(&mut p)).unwrap();
            let encoding = String::from_utf8(string(&mut p)).unwrap();
            let data = string(&mut p);
            out.push((name, encoding, data));
        }
        at += 9 + len;
    }
    assert_eq!(at, end, "{}: summary records overrun", path.display());
    out
}

#[test]
fn bag_schemas_of_linematch_types_are_built_from_the_files() {
    let bags = pkg_dir().join("../bags");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&bags)
        .unwrap()
        .map(|e| e.unwrap().path().join("scan.mcap"))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no bags under {}", bags.display());
    for path in paths {
        let mut seen = BTreeSet::new();
        for (name, encoding, data) in mcap_summary_schemas(&path) {
            if !name.starts_with("linematch_msgs/") {
                continue;
            }
            let short = name.rsplit('/').next().unwrap();
            let file = read(&format!("msg/{short}.msg"));
            let data = String::from_utf8(data).unwrap();
            let def = all_definitions()
                .into_iter()
                .find(|d| d.type_name == name)
                .unwrap_or_else(|| panic!("{}: {name} is no crate type", path.display()));
            assert_eq!(encoding, "ros2msg");
            // The schema's own part is the file, byte for byte; the rest its dependencies.
            let own = data
                .split(&format!("{}\n", msgs::SCHEMA_SEPARATOR))
                .next()
                .unwrap();
            assert_eq!(own, file, "{}: {name}", path.display());
            assert_eq!(data, ros2msg_schema(def), "{}: {name}", path.display());
            seen.insert(name);
        }
        // What a recorded scan carries: its bookkeeping topics.
        assert!(
            seen.contains(ScanEvent::TYPE_NAME) && seen.contains(FrameInfo::TYPE_NAME),
            "{}: {seen:?}",
            path.display()
        );
    }
}

// ---------------------------------------------------------------------------
// package.xml and CMakeLists.txt.

/// One XML element: name, attributes, its own text (concatenated), children.
#[derive(Debug, Default)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    children: Vec<Element>,
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
    fn all(&self, name: &str) -> Vec<&Element> {
        self.children.iter().filter(|c| c.name == name).collect()
    }
    fn texts(&self, name: &str) -> Vec<&str> {
        self.all(name).iter().map(|c| c.text.trim()).collect()
    }
}

fn is_name_char(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | ':')
}

/// Replaces the five predefined entities and character references; errors on any
/// other `&` or on a `<`.
fn unescape(s: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find(['&', '<']) {
        out.push_str(&rest[..i]);
        if rest[i..].starts_with('<') {
            return Err(format!("`<` in text or attribute: {s:?}"));
        }
        let end = rest[i..]
            .find(';')
            .ok_or_else(|| format!("unterminated entity in {s:?}"))?;
        let ent = &rest[i + 1..i + end];
        out.push(match ent {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let n = ent
                    .strip_prefix("#x")
                    .map(|h| u32::from_str_radix(h, 16))
                    .or_else(|| ent.strip_prefix('#').map(str::parse::<u32>))
                    .ok_or_else(|| format!("unknown entity &{ent};"))?
                    .map_err(|e| format!("&{ent};: {e}"))?;
                char::from_u32(n).ok_or_else(|| format!("&{ent};"))?
            }
        });
        rest = &rest[i + end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// A small well-formedness check and reader, enough for package.xml: an optional
/// XML declaration and processing instructions, comments, one root element, nested
/// elements whose end tags match, quoted attributes (once each), entities.
fn parse_xml(src: &str) -> Result<Element, String> {
    let mut stack: Vec<Element> = vec![Element::default()]; // the document
    let mut rest = src.strip_prefix('\u{feff}').unwrap_or(src);
    let mut root_done = false;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            if stack.len() > 1 || !rest.trim().is_empty() {
                return Err(format!(
                    "text outside the root or unclosed elements: {rest:?}"
                ));
            }
            break;
        };
        let text = &rest[..lt];
        if stack.len() == 1 && !text.trim().is_empty() {
            return Err(format!("text outside the root element: {text:?}"));
        }
        let t = unescape(text)?;
        stack.last_mut().unwrap().text.push_str(&t);
        rest = &rest[lt..];
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unterminated comment")?;
            if r[..end].contains("--") {
                return Err("`--` inside a comment".into());
            }
            rest = &r[end + 3..];
        } else if let Some(r) = rest.strip_prefix("<?") {
            if stack.len() > 1 {
                // Allowed by XML, but package.xml has none inside elements.
                return Err("processing instruction inside an element".into());
            }
            let end = r.find("?>").ok_or("unterminated processing instruction")?;
            let target: String = r.chars().take_while(|&c| is_name_char(c)).collect();
            if target.is_empty() {
                return Err("processing instruction without a target".into());
            }
            if target.eq_ignore_ascii_case("xml") && src[..src.len() - rest.len()].trim() != "" {
                return Err("the XML declaration is not at the start".into());
            }
            rest = &r[end + 2..];
        } else if rest.starts_with("<!") {
            return Err("DOCTYPE / CDATA are not expected in package.xml".into());
        } else if let Some(r) = rest.strip_prefix("</") {
            let end = r.find('>').ok_or("unterminated end tag")?;
            let name = r[..end].trim_end();
            let el = stack.pop().unwrap();
            if stack.is_empty() || el.name != name {
                return Err(format!("end tag </{name}> closes <{}>", el.name));
            }
            stack.last_mut().unwrap().children.push(el);
            if stack.len() == 1 {
                root_done = true;
            }
            rest = &r[end + 1..];
        } else {
            let r = &rest[1..];
            if stack.len() == 1 && root_done {
                return Err("a second root element".into());
            }
            let name: String = r.chars().take_while(|&c| is_name_char(c)).collect();
            if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit() || c == '-') {
                return Err(format!("bad tag name at {:?}", &r[..r.len().min(20)]));
            }
            let mut el = Element {
                name: name.clone(),
                ..Element::default()
            };
            let mut a = &r[name.len()..];
            loop {
                let trimmed = a.trim_start();
                let had_space = trimmed.len() < a.len();
                a = trimmed;
                if let Some(x) = a.strip_prefix("/>") {
                    stack.last_mut().unwrap().children.push(el);
                    if stack.len() == 1 {
                        root_done = true;
                    }
                    rest = x;
                    break;
                }
                if let Some(x) = a.strip_prefix('>') {
                    stack.push(el);
                    rest = x;
                    break;
                }
                if !had_space {
                    return Err(format!("<{name}>: attributes need white space before them"));
                }
                let an: String = a.chars().take_while(|&c| is_name_char(c)).collect();
                if an.is_empty() {
                    return Err(format!(
                        "<{name}>: bad attribute at {:?}",
                        &a[..a.len().min(20)]
                    ));
                }
                a = a[an.len()..].trim_start();
                a = a
                    .strip_prefix('=')
                    .ok_or_else(|| format!("<{name}>: attribute {an} without `=`"))?
                    .trim_start();
                let q = a
                    .chars()
                    .next()
                    .filter(|&c| c == '"' || c == '\'')
                    .ok_or_else(|| format!("<{name}>: attribute {an} is not quoted"))?;
                let close = a[1..]
                    .find(q)
                    .ok_or_else(|| format!("<{name}>: attribute {an} unterminated"))?;
                let value = unescape(&a[1..1 + close])?;
                if el.attr(&an).is_some() {
                    return Err(format!("<{name}>: attribute {an} twice"));
                }
                el.attrs.push((an, value));
                a = &a[close + 2..];
            }
        }
    }
    if stack.len() != 1 {
        return Err(format!("<{}> is not closed", stack.last().unwrap().name));
    }
    let mut doc = stack.pop().unwrap();
    match doc.children.len() {
        1 => Ok(doc.children.pop().unwrap()),
        n => Err(format!("{n} root elements")),
    }
}

#[test]
fn the_xml_reader_refuses_what_is_not_well_formed() {
    let ok = parse_xml(
        "<?xml version=\"1.0\"?>\n<!-- c -->\n<a x=\"1\" y='&amp;'><b>t &lt; u</b><c/></a>\n",
    )
    .unwrap();
    assert_eq!((ok.name.as_str(), ok.attr("y")), ("a", Some("&")));
    assert_eq!(ok.texts("b"), ["t < u"]);
    assert_eq!(ok.all("c").len(), 1);
    for bad in [
        "<a><b></a></b>",
        "<a>",
        "<a></a><b/>",
        "<a x=1/>",
        "<a x=\"1\" x=\"2\"/>",
        "<a>&nbsp;</a>",
        "<a>x & y</a>",
        "<a><!-- x -- y --></a>",
        "text<a/>",
        "<a/>\n<?xml version=\"1.0\"?>",
        "<a x=\"1\"y=\"2\"/>",
    ] {
        assert!(parse_xml(bad).is_err(), "{bad:?} was accepted");
    }
}

#[test]
fn package_xml_is_a_format_3_interface_package() {
    let p = parse_xml(&read("package.xml")).unwrap();
    assert_eq!(p.name, "package");
    assert_eq!(p.attr("format"), Some("3"));
    assert_eq!(p.texts("name"), [PACKAGE]);
    // What format 3 requires once or more: version, description, maintainer (with
    // an e-mail), license.
    let version = p.texts("version");
    assert_eq!(version.len(), 1);
    assert_eq!(
        version[0],
        env!("CARGO_PKG_VERSION"),
        "same version as the crate"
    );
    assert_eq!(p.texts("description").len(), 1);
    assert!(!p.texts("description")[0].is_empty());
    let maintainers = p.all("maintainer");
    assert!(!maintainers.is_empty());
    assert!(maintainers
        .iter()
        .all(|m| m.attr("email").is_some_and(|e| e.contains('@')) && !m.text.trim().is_empty()));
    assert_eq!(p.texts("license"), [env!("CARGO_PKG_LICENSE")]);

    let buildtool = p.texts("buildtool_depend");
    for t in ["ament_cmake", "rosidl_default_generators"] {
        assert!(buildtool.contains(&t), "buildtool_depend {t}");
    }
    assert!(p.texts("exec_depend").contains(&"rosidl_default_runtime"));
    assert_eq!(p.texts("member_of_group"), ["rosidl_interface_packages"]);
    let depend = p.texts("depend");
    for used in used_packages() {
        assert!(depend.contains(&used), "<depend>{used}</depend>");
    }
    let export = p.all("export");
    assert_eq!(export.len(), 1);
    assert_eq!(export[0].texts("build_type"), ["ament_cmake"]);
}

/// CMake's commands as `(name, arguments)`, comments stripped, quotes removed.
fn cmake_commands(src: &str) -> Vec<(String, Vec<String>)> {
    let no_comments: String = src
        .lines()
        .map(|l| {
            // No `#` inside quoted arguments in our file.
            l.split('#').next().unwrap()
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = Vec::new();
    let mut rest = no_comments.as_str();
    while let Some(open) = rest.find('(') {
        let name = rest[..open].split_whitespace().last().unwrap().to_string();
        let close = open + rest[open..].find(')').unwrap();
        let args = rest[open + 1..close]
            .split_whitespace()
            .map(|a| a.trim_matches('"').to_string())
            .collect();
        out.push((name, args));
        rest = &rest[close + 1..];
    }
    out
}

#[test]
fn cmakelists_generates_every_file_and_names_the_packages_used() {
    let cmds = cmake_commands(&read("CMakeLists.txt"));
    let find = |name: &str| -> Vec<&Vec<String>> {
        cmds.iter()
            .filter(|(n, _)| n == name)
            .map(|(_, a)| a)
            .collect()
    };
    let package = parse_xml(&read("package.xml")).unwrap();
    assert_eq!(
        find("project"),
        [&vec![package.texts("name")[0].to_string()]]
    );
    let found: Vec<&str> = find("find_package")
        .iter()
        .map(|a| {
            assert_eq!(a.get(1).map(String::as_str), Some("REQUIRED"), "{a:?}");
            a[0].as_str()
        })
        .collect();
    for f in ["ament_cmake", "rosidl_default_generators"]
        .into_iter()
        .chain(used_packages())
    {
        assert!(found.contains(&f), "find_package({f} REQUIRED)");
    }
    let gen = find("rosidl_generate_interfaces");
    assert_eq!(gen.len(), 1);
    let args = gen[0];
    assert_eq!(args[0], "${PROJECT_NAME}");
    let deps_at = args
        .iter()
        .position(|a| a == "DEPENDENCIES")
        .expect("DEPENDENCIES");
    let listed: BTreeSet<String> = args[1..deps_at].iter().cloned().collect();
    assert_eq!(listed.len(), deps_at - 1, "a file listed twice");
    let on_disk: BTreeSet<String> = files("msg", "msg")
        .into_iter()
        .map(|(n, _)| format!("msg/{n}.msg"))
        .chain(
            files("action", "action")
                .into_iter()
                .map(|(n, _)| format!("action/{n}.action")),
        )
        .collect();
    assert_eq!(listed, on_disk);
    let deps: BTreeSet<&str> = args[deps_at + 1..].iter().map(String::as_str).collect();
    assert_eq!(deps, used_packages());
    assert_eq!(find("ament_package").len(), 1);
}

// ---------------------------------------------------------------------------
// rosbags' parser against the Rust structs.

/// What a value serialises as: its ROS type and, for a struct, its fields in serde
/// order as `(name, ROS type)`.
#[derive(Debug)]
struct Shape {
    ros: String,
    fields: Vec<(String, String)>,
}

impl Shape {
    fn base(ros: &str) -> Result<Shape, Error> {
        Ok(Shape {
            ros: ros.to_string(),
            fields: Vec::new(),
        })
    }
}

/// The ROS type name of a nested struct from its Rust (serde) name: the crate's one
/// definition of that name.
fn ros_type_of_struct(rust_name: &str) -> String {
    let defs: Vec<&MessageDefinition> = all_definitions()
        .into_iter()
        .filter(|d| d.name == rust_name)
        .collect();
    match defs.as_slice() {
        [d] => d.type_name.to_string(),
        _ => format!("<Rust struct {rust_name}: {} definitions>", defs.len()),
    }
}

/// A `Serializer` that records types instead of bytes.
struct TypeOf;

struct StructShape {
    name: &'static str,
    fields: Vec<(String, String)>,
}

struct SeqShape {
    elem: Option<String>,
    fixed: Option<usize>,
}

impl SeqShape {
    fn push<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        let t = v.serialize(TypeOf)?.ros;
        match &self.elem {
            Some(e) if *e != t => Err(ser::Error::custom(format!("mixed sequence {e} / {t}"))),
            _ => {
                self.elem = Some(t);
                Ok(())
            }
        }
    }
    fn finish(self) -> Result<Shape, Error> {
        let elem = self.elem.ok_or_else(|| {
            <Error as ser::Error>::custom("an empty sequence: give the sample an element")
        })?;
        Shape::base(&match self.fixed {
            Some(n) => format!("{elem}[{n}]"),
            None => format!("{elem}[]"),
        })
    }
}

impl ser::SerializeStruct for StructShape {
    type Ok = Shape;
    type Error = Error;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), Error> {
        self.fields
            .push((key.to_string(), value.serialize(TypeOf)?.ros));
        Ok(())
    }
    fn end(self) -> Result<Shape, Error> {
        Ok(Shape {
            ros: ros_type_of_struct(self.name),
            fields: self.fields,
        })
    }
}

impl ser::SerializeSeq for SeqShape {
    type Ok = Shape;
    type Error = Error;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        self.push(v)
    }
    fn end(self) -> Result<Shape, Error> {
        self.finish()
    }
}

impl ser::SerializeTuple for SeqShape {
    type Ok = Shape;
    type Error = Error;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        self.push(v)
    }
    fn end(self) -> Result<Shape, Error> {
        self.finish()
    }
}

fn unsupported(what: &str) -> Error {
    ser::Error::custom(format!("{what} has no ROS 2 message type here"))
}

impl ser::Serializer for TypeOf {
    type Ok = Shape;
    type Error = Error;
    type SerializeSeq = SeqShape;
    type SerializeTuple = SeqShape;
    type SerializeTupleStruct = Impossible<Shape, Error>;
    type SerializeTupleVariant = Impossible<Shape, Error>;
    type SerializeMap = Impossible<Shape, Error>;
    type SerializeStruct = StructShape;
    type SerializeStructVariant = Impossible<Shape, Error>;

    fn serialize_bool(self, _: bool) -> Result<Shape, Error> {
        Shape::base("bool")
    }
    fn serialize_i8(self, _: i8) -> Result<Shape, Error> {
        Shape::base("int8")
    }
    fn serialize_i16(self, _: i16) -> Result<Shape, Error> {
        Shape::base("int16")
    }
    fn serialize_i32(self, _: i32) -> Result<Shape, Error> {
        Shape::base("int32")
    }
    fn serialize_i64(self, _: i64) -> Result<Shape, Error> {
        Shape::base("int64")
    }
    fn serialize_u8(self, _: u8) -> Result<Shape, Error> {
        Shape::base("uint8")
    }
    fn serialize_u16(self, _: u16) -> Result<Shape, Error> {
        Shape::base("uint16")
    }
    fn serialize_u32(self, _: u32) -> Result<Shape, Error> {
        Shape::base("uint32")
    }
    fn serialize_u64(self, _: u64) -> Result<Shape, Error> {
        Shape::base("uint64")
    }
    fn serialize_f32(self, _: f32) -> Result<Shape, Error> {
        Shape::base("float32")
    }
    fn serialize_f64(self, _: f64) -> Result<Shape, Error> {
        Shape::base("float64")
    }
    fn serialize_char(self, _: char) -> Result<Shape, Error> {
        Err(unsupported("char"))
    }
    fn serialize_str(self, _: &str) -> Result<Shape, Error> {
        Shape::base("string")
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Shape, Error> {
        Shape::base("uint8[]") // serde_bytes
    }
    fn serialize_none(self) -> Result<Shape, Error> {
        Err(unsupported("Option"))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Shape, Error> {
        Err(unsupported("Option"))
    }
    fn serialize_unit(self) -> Result<Shape, Error> {
        Err(unsupported("()"))
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<Shape, Error> {
        Err(unsupported(name))
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Shape, Error> {
        Err(unsupported(name))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: &T,
    ) -> Result<Shape, Error> {
        Err(unsupported(name))
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Shape, Error> {
        Err(unsupported(name))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<SeqShape, Error> {
        Ok(SeqShape {
            elem: None,
            fixed: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqShape, Error> {
        Ok(SeqShape {
            elem: None,
            fixed: Some(len),
        })
    }
    fn serialize_tuple_struct(
        self,
        name: &'static str,
        _: usize,
    ) -> Result<Impossible<Shape, Error>, Error> {
        Err(unsupported(name))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Impossible<Shape, Error>, Error> {
        Err(unsupported(name))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Impossible<Shape, Error>, Error> {
        Err(unsupported("a map"))
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<StructShape, Error> {
        Ok(StructShape {
            name,
            fields: Vec::new(),
        })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Impossible<Shape, Error>, Error> {
        Err(unsupported(name))
    }
}

/// The fields of a message as its Rust struct serialises them.
fn rust_fields<M: RosMessage>(sample: &M) -> Vec<(String, String)> {
    sample
        .serialize(TypeOf)
        .unwrap_or_else(|e| panic!("{}: {e}", M::TYPE_NAME))
        .fields
}

#[test]
fn the_type_recorder_sees_rust_types() {
    // The recorder on standard types whose .msg is known: what it says is what the
    // comparison with rosbags rests on.
    use msgs::sensor_msgs::CameraInfo;
    let f = rust_fields(&common::camera_info());
    let get = |n: &str| f.iter().find(|(k, _)| k == n).unwrap().1.as_str();
    assert_eq!(get("header"), "std_msgs/msg/Header");
    assert_eq!(get("height"), "uint32");
    assert_eq!(get("distortion_model"), "string");
    assert_eq!(get("d"), "float64[]");
    assert_eq!(get("k"), "float64[9]");
    assert_eq!(get("roi"), "sensor_msgs/msg/RegionOfInterest");
    assert_eq!(
        f.len(),
        CameraInfo::MSG_TEXT
            .lines()
            .filter(|l| !l.is_empty())
            .count()
    );
    let image = rust_fields(&common::image());
    assert!(image.contains(&("data".to_string(), "uint8[]".to_string())));
    assert!(
        common::time().serialize(TypeOf).unwrap().fields
            == [
                ("sec".to_string(), "int32".to_string()),
                ("nanosec".to_string(), "uint32".to_string())
            ]
    );
}

/// Parses the interface files with rosbags (and package.xml with ElementTree) and
/// prints one line per finding, tab-separated:
/// `TYPE name`, `CONST name type value`, `FIELD name type`, `XML root format name`.
const ROSBAGS_SCRIPT: &str = r#"
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.base import Nodetype

root = Path(sys.argv[1])
pkg = "linematch_msgs"

def ty(t):
    kind, rest = t
    if kind == Nodetype.BASE:
        name, bound = rest
        return f"{name}<={bound}" if bound else name
    if kind == Nodetype.NAME:
        return rest
    if kind == Nodetype.ARRAY:
        return f"{ty(rest[0])}[{rest[1]}]"
    if kind == Nodetype.SEQUENCE:
        return f"{ty(rest[0])}[<={rest[1]}]" if rest[1] else f"{ty(rest[0])}[]"
    raise ValueError(f"unknown node type {kind}")

def emit(text, name):
    types = get_types_from_msg(text, name)
    if list(types) != [name]:
        raise ValueError(f"{name}: rosbags gave {list(types)}")
    consts, fields = types[name]
    print(f"TYPE\t{name}")
    for c in consts:
        print("CONST\t" + "\t".join(str(x) for x in c))
    for fname, t in fields:
        print(f"FIELD\t{fname}\t{ty(t)}")

for f in sorted((root / "msg").glob("*.msg")):
    emit(f.read_text(), f"{pkg}/msg/{f.stem}")
for f in sorted((root / "action").glob("*.action")):
    # As rosidl_adapter's parse_action_string: split on the lines that are `---`.
    lines = f.read_text().splitlines()
    seps = [i for i, l in enumerate(lines) if l == "---"]
    if len(seps) != 2:
        raise ValueError(f"{f}: {len(seps)} separator lines")
    parts = ["\n".join(lines[: seps[0]]), "\n".join(lines[seps[0] + 1 : seps[1]]),
             "\n".join(lines[seps[1] + 1 :])]
    for part, suffix in zip(parts, ["Goal", "Result", "Feedback"]):
        emit(part + "\n", f"{pkg}/action/{f.stem}_{suffix}")

x = ET.parse(root / "package.xml").getroot()
print(f"XML\t{x.tag}\t{x.get('format')}\t{x.findtext('name')}")
"#;

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(testenv::PEERS, "rosbags does not parse msgs/msg and msgs/action")
}

#[derive(Debug, Default, PartialEq)]
struct Parsed {
    consts: Vec<(String, String, String)>,
    fields: Vec<(String, String)>,
}

fn expected_consts(type_name: &str) -> Vec<(String, String, String)> {
    let c = |n: &str, v: u8| (n.to_string(), "uint8".to_string(), v.to_string());
    if type_name == ScanEvent::TYPE_NAME {
        vec![
            c("START", ScanEvent::START),
            c("COMPLETE", ScanEvent::COMPLETE),
            c("ABORT", ScanEvent::ABORT),
        ]
    } else if type_name == FrameInfo::TYPE_NAME {
        vec![
            c("LINE", FrameInfo::LINE),
            c("BLACK", FrameInfo::BLACK),
            c("WHITE", FrameInfo::WHITE),
            c("TEXTURE", FrameInfo::TEXTURE),
        ]
    } else if type_name == InspectionVerdict::TYPE_NAME {
        vec![
            c("PASS", InspectionVerdict::PASS),
            c("FAIL", InspectionVerdict::FAIL),
            c("UNCERTAIN", InspectionVerdict::UNCERTAIN),
        ]
    } else {
        Vec::new()
    }
}

#[test]
fn rosbags_parses_every_file_to_the_rust_fields() {
    let Some(py) = peers_python() else {
        return;
    };
    let o = Command::new(&py)
        .arg("-c")
        .arg(ROSBAGS_SCRIPT)
        .arg(pkg_dir())
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", py.display()));
    assert!(
        o.status.success(),
        "rosbags parse: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8(o.stdout).unwrap();
    let mut parsed: Vec<(String, Parsed)> = Vec::new();
    let mut xml = None;
    for line in out.lines() {
        let cols: Vec<&str> = line.split('\t').collect();
        match cols.as_slice() {
            ["TYPE", name] => parsed.push((name.to_string(), Parsed::default())),
            ["CONST", n, t, v] => parsed.last_mut().unwrap().1.consts.push((
                n.to_string(),
                t.to_string(),
                v.to_string(),
            )),
            ["FIELD", n, t] => parsed
                .last_mut()
                .unwrap()
                .1
                .fields
                .push((n.to_string(), t.to_string())),
            ["XML", root, format, name] => xml = Some((*root, *format, *name)),
            _ => panic!("unexpected line {line:?}"),
        }
    }
    assert_eq!(
        xml,
        Some(("package", "3", PACKAGE)),
        "ElementTree on package.xml"
    );

    // The Rust side: every linematch_msgs type of the crate, from its struct.
    let mut rust: Vec<(&str, Vec<(String, String)>)> = vec![
        (ScanEvent::TYPE_NAME, rust_fields(&common::scan_event())),
        (FrameInfo::TYPE_NAME, rust_fields(&common::frame_info())),
        (
            msgs::linematch_msgs::Metric::TYPE_NAME,
            rust_fields(&common::metric()),
        ),
        (
            msgs::linematch_msgs::InspectionVerdict::TYPE_NAME,
            rust_fields(&common::inspection_verdict()),
        ),
        (
            msgs::linematch_msgs::ScanGoal::TYPE_NAME,
            rust_fields(&common::scan_goal()),
        ),
        (
            msgs::linematch_msgs::ScanResult::TYPE_NAME,
            rust_fields(&common::scan_result()),
        ),
        (
            msgs::linematch_msgs::ScanFeedback::TYPE_NAME,
            rust_fields(&common::scan_feedback()),
        ),
    ];
    rust.sort();
    let mut crate_types: Vec<&str> = crate_defs("msg")
        .into_iter()
        .chain(crate_defs("action"))
        .map(|d| d.type_name)
        .collect();
    crate_types.sort_unstable();
    assert_eq!(
        rust.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
        crate_types,
        "every linematch_msgs type is compared"
    );
    parsed.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(
        parsed.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
        crate_types,
        "the types rosbags read from the files"
    );
    for ((name, p), (_, fields)) in parsed.iter().zip(&rust) {
        assert_eq!(
            &p.fields, fields,
            "{name}: rosbags (left) against the Rust struct"
        );
        assert_eq!(p.consts, expected_consts(name), "{name}: constants");
    }
}
