//! Arms described in URDF (docs/model.md, "URDF arms"): the file parsed by
//! `urdf-rs`, reduced to the serial chain armsweep simulates.
//!
//! - Revolute and continuous joints on the chain are the arm's joints.
//!   Every other joint (fixed, prismatic, floating, planar, and any joint
//!   off the chain) is locked at 0, and its child link's inertia is merged
//!   rigidly into its parent's, as Pinocchio's reduced models do.
//! - The chain runs from the root link to `tip_link` if one is given.
//!   Otherwise it runs to the one leaf whose path holds every moving joint;
//!   if the moving joints branch, the file is refused with the list of
//!   leaves.
//! - Joint `i`'s frame is turned once, when the chain is built, so that its
//!   axis is z ([`Chain`]'s convention): `J_i = T_origin · R_align · Rz(q_i)`
//!   with `R_align ẑ = axis`, and the child link's frame is
//!   `J_i · R_alignᵀ`.
//! - Gravity is −9.81 m/s² along the root link's z. The tool point is the
//!   tip link's origin (without `tip_link`, the last moving joint's child,
//!   or the link its fixed joints lead to when they lead to exactly one).
//!
//! A refusal names the element and its line. Meshes, visuals and
//! collisions are ignored: the dynamics need none of them.

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use std::collections::HashMap;
use std::path::Path;

use armsweep_core::dynamics::{
    add_point_inertia, mat_vec, matmul3, transpose3, Body, Chain, JointFrame, Mat3, GRAVITY,
    IDENTITY, MAX_DOF,
};
use urdf_rs::JointType;

/// A URDF arm reduced to its chain.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfArm {
    /// The file's `<robot name>`.
    pub name: String,
    /// The chain's joints, root to tip.
    pub joint_names: Vec<String>,
    /// The chain, without friction or payload.
    pub chain: Chain,
    /// Each chain joint's `<limit>` (`None` for a continuous joint without
    /// one; a continuous joint without position limits has ±inf).
    pub limits: Vec<Option<JointLimit>>,
    /// The joints locked at 0 that are not `fixed` (prismatic fingers,
    /// joints off the chain).
    pub locked: Vec<String>,
    /// The link whose origin is the tool point.
    pub tip_link: String,
}

/// One joint's `<limit>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit {
    /// [rad].
    pub lower: f64,
    /// [rad].
    pub upper: f64,
    /// Largest joint torque [N m]; 0 when not given.
    pub effort: f64,
    /// Largest joint speed [rad/s]; 0 when not given.
    pub velocity: f64,
}

impl UrdfArm {
    /// Each chain joint's limits for the results' `position_limit_ratio_jN`
    /// and `velocity_limit_ratio_jN` (docs/model.md section 9): its
    /// `<limit lower upper>` as the position range (none for a continuous
    /// joint's ±inf, or a zero range such as a `<limit>` without `lower` and
    /// `upper`), its `velocity` (none when 0, i.e. not given); no limit for a
    /// joint without `<limit>`.
    pub fn joint_limits(&self) -> Vec<armsweep_core::JointLimits> {
        use armsweep_core::JointLimits;
        self.limits
            .iter()
            .map(|l| match l {
                Some(l) => JointLimits {
                    lower: l.lower,
                    upper: l.upper,
                    velocity: if l.velocity > 0.0 {
                        l.velocity
                    } else {
                        f64::INFINITY
                    },
                },
                None => JointLimits::NONE,
            })
            .collect()
    }
}

/// Why a URDF file cannot be simulated: where, and what would be right.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct UrdfError {
    pub file: String,
    /// 1-based line of the element at fault, when one is.
    pub line: Option<usize>,
    pub message: String,
}

/// The deepest element nesting read: a URDF nests a few levels (`robot`,
/// `link`, `inertial`, `origin`; `gazebo` extensions a few more), and
/// deeper files would exhaust the stack of the tree urdf-rs builds.
pub const MAX_DEPTH: usize = 100;

/// The most elements read: an arm has tens of links and joints, each a
/// handful of elements.
pub const MAX_ELEMENTS: usize = 100_000;

/// The start of the refusal of a xacro file.
const XACRO_HINT: &str = "this is a xacro file, not URDF: expand it first";

/// Reads and reduces the URDF file at `path`: a regular file of at most
/// [`crate::input::MAX_URDF_BYTES`].
pub fn load(path: &Path, tip_link: Option<&str>) -> Result<UrdfArm, UrdfError> {
    let file = path.display().to_string();
    let cannot = |message: String| UrdfError {
        file: file.clone(),
        line: None,
        message,
    };
    let lower = file.to_ascii_lowercase();
    if lower.ends_with(".xacro") {
        return Err(cannot(format!(
            "{XACRO_HINT} (`xacro {} > arm.urdf`) and give the .urdf",
            path.display()
        )));
    }
    let bytes = super::pinned::read(path, crate::input::MAX_URDF_BYTES)
        .map(|p| p.bytes.to_vec())
        .map_err(|e| cannot(format!("cannot read the URDF file: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| UrdfError {
        line: Some(
            1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count(),
        ),
        ..cannot("not a text file (invalid UTF-8): a URDF file is XML text in UTF-8".into())
    })?;
    parse(&text, &file, tip_link)
}

/// Reduces URDF `text` (named `file` in errors).
pub fn parse(text: &str, file: &str, tip_link: Option<&str>) -> Result<UrdfArm, UrdfError> {
    parse_with(text, file, tip_link, true)
}

/// [`parse`], with the triangle inequality of the inertia tensors checked
/// or not (`triangle`): some published tables break it (the Puma 560's
/// link 3: 0.0125 + 0.066 < 0.086 kg m^2), and a test that writes such a
/// table as URDF must read it as it is.
pub fn parse_with(
    text: &str,
    file: &str,
    tip_link: Option<&str>,
    triangle: bool,
) -> Result<UrdfArm, UrdfError> {
    let source = Source::new(text, file)?;
    // (A <transmission>'s `<joint name>` has no type: it is not a joint.)
    for (at, attrs) in source.tags("joint") {
        let Some(kind) = attr(attrs, "type") else {
            continue;
        };
        if !KNOWN_TYPES.contains(&kind) {
            let name = attr(attrs, "name").unwrap_or("?");
            return Err(source.err_at(
                at,
                format!(
                    "joint `{name}` has type `{kind}`, which URDF does not define: use one of {}",
                    KNOWN_TYPES.join(", ")
                ),
            ));
        }
    }
    if source.tags("robot").is_empty() {
        return Err(source.err(None, "not a URDF file: it has no <robot> element"));
    }
    source.refuse_non_finite()?;
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| source.err(None, format!("not a URDF file armsweep can read: {e}")))?;
    Tree::new(&robot, &source)?.reduce(tip_link, triangle)
}

const KNOWN_TYPES: &[&str] = &[
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The file's elements, found in one pass of a streaming XML reader
/// (comments, CDATA and declarations are not elements), and where its
/// lines start, for located errors. Building it refuses what is not
/// well-formed XML, a xacro file, and a file nested deeper than
/// [`MAX_DEPTH`] or with more than [`MAX_ELEMENTS`] elements, before
/// urdf-rs builds a tree of it.
struct Source<'a> {
    file: &'a str,
    /// The byte offset at which each line starts.
    line_starts: Vec<usize>,
    /// Every element in file order: the offset of its `<`, its name and
    /// its attribute text (up to the `>`).
    elements: Vec<(usize, &'a str, &'a str)>,
    /// Per element, the name of the element it is in ("" for the root).
    parents: Vec<&'a str>,
}

impl<'a> Source<'a> {
    fn new(text: &'a str, file: &'a str) -> Result<Self, UrdfError> {
        use quick_xml::events::Event;
        let mut source = Source {
            file,
            line_starts: std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect(),
            elements: Vec::new(),
            parents: Vec::new(),
        };
        let mut open: Vec<&'a str> = Vec::new();
        let mut reader = quick_xml::Reader::from_str(text);
        let mut depth = 0usize;
        loop {
            let before = reader.buffer_position() as usize;
            let event = match reader.read_event() {
                Ok(event) => event,
                Err(e) => {
                    let at = reader.error_position() as usize;
                    return Err(source.err_at(at, format!("not well-formed XML: {e}")));
                }
            };
            let (e, opens) = match &event {
                Event::Start(e) => (e, true),
                Event::Empty(e) => (e, false),
                Event::End(_) => {
                    depth = depth.saturating_sub(1);
                    open.pop();
                    continue;
                }
                Event::Eof => break,
                _ => continue,
            };
            let end = reader.buffer_position() as usize;
            let at = before + text.get(before..end).and_then(|t| t.find('<')).unwrap_or(0);
            let name_end = at + 1 + e.name().as_ref().len();
            let name = text.get(at + 1..name_end).unwrap_or("");
            let attrs = text.get(name_end..end.saturating_sub(1)).unwrap_or("");
            if name.starts_with("xacro:") {
                return Err(source.err_at(
                    at,
                    format!("{XACRO_HINT} (`xacro arm.urdf.xacro > arm.urdf`) and give the .urdf"),
                ));
            }
            if source.elements.len() == MAX_ELEMENTS {
                return Err(source.err_at(at, format!("the file has more than {MAX_ELEMENTS} elements, the most armsweep reads (an arm's URDF has tens of links and joints, a few elements each)")));
            }
            source.elements.push((at, name, attrs));
            source.parents.push(open.last().copied().unwrap_or(""));
            if opens {
                open.push(name);
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(source.err_at(at, format!("elements nest more than {MAX_DEPTH} deep here, the most armsweep reads (a URDF nests a few levels: robot, link, inertial, origin)")));
                }
            }
        }
        Ok(source)
    }

    /// Refuses, at its line, a non-finite number (NaN, ±inf, or one too
    /// large for f64) in what the dynamics read: a joint's or an
    /// inertial's `<origin xyz rpy>`, `<mass value>`, `<inertia ixx … izz>`,
    /// `<axis xyz>` and `<limit lower upper effort velocity>` (±inf
    /// position limits are what a continuous joint has; they are checked
    /// with the joint).
    fn refuse_non_finite(&self) -> Result<(), UrdfError> {
        const READ: &[(&str, &[&str], &[&str])] = &[
            ("origin", &["joint", "inertial"], &["xyz", "rpy"]),
            ("mass", &["inertial"], &["value"]),
            (
                "inertia",
                &["inertial"],
                &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"],
            ),
            ("axis", &["joint"], &["xyz"]),
            (
                "limit",
                &["joint"],
                &["lower", "upper", "effort", "velocity"],
            ),
        ];
        for (k, &(at, name, attrs)) in self.elements.iter().enumerate() {
            let Some((_, parents, keys)) = READ.iter().find(|(tag, _, _)| *tag == name) else {
                continue;
            };
            if !parents.contains(&self.parents[k]) {
                continue;
            }
            for key in *keys {
                let Some(value) = attr(attrs, key) else {
                    continue;
                };
                let infinite_ok = name == "limit" && (*key == "lower" || *key == "upper");
                let bad = value.split_whitespace().find(|t| {
                    t.parse::<f64>()
                        .is_ok_and(|x| x.is_nan() || (x.is_infinite() && !infinite_ok))
                });
                if let Some(t) = bad {
                    return Err(self.err_at(
                        at,
                        format!(
                            "<{name} {key}=\"{value}\"> in <{}> holds the non-finite number `{t}`: give finite numbers ({})",
                            self.parents[k],
                            match name {
                                "origin" => "xyz in m, rpy in rad",
                                "mass" => "kg",
                                "inertia" => "kg m^2",
                                "axis" => "a direction, any non-zero length",
                                _ => "rad, N m, rad/s; a continuous joint may omit lower and upper",
                            }
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every `<tag …>` element: its offset and its attribute text.
    fn tags(&self, tag: &str) -> Vec<(usize, &'a str)> {
        self.elements
            .iter()
            .filter(|(_, name, _)| *name == tag)
            .map(|&(at, _, attrs)| (at, attrs))
            .collect()
    }

    /// The offset of `<tag name="NAME"` (for joints, the one with a type:
    /// a `<transmission>` names joints too).
    fn find(&self, tag: &str, name: &str) -> Option<usize> {
        self.tags(tag)
            .into_iter()
            .find(|(_, attrs)| {
                attr(attrs, "name") == Some(name)
                    && (tag != "joint" || attr(attrs, "type").is_some())
            })
            .map(|(at, _)| at)
    }

    /// The line of the `nth` (0-based) `<tag name="NAME"` (for joints,
    /// of those with a type).
    fn line_of_nth(&self, tag: &str, name: &str, nth: usize) -> Option<usize> {
        self.tags(tag)
            .into_iter()
            .filter(|(_, attrs)| {
                attr(attrs, "name") == Some(name)
                    && (tag != "joint" || attr(attrs, "type").is_some())
            })
            .nth(nth)
            .map(|(at, _)| self.line(at))
    }

    /// The 1-based line of byte `offset`.
    fn line(&self, offset: usize) -> usize {
        self.line_starts.partition_point(|&start| start <= offset)
    }

    fn err(&self, line: Option<usize>, message: impl Into<String>) -> UrdfError {
        UrdfError {
            file: self.file.into(),
            line,
            message: message.into(),
        }
    }

    fn err_at(&self, offset: usize, message: impl Into<String>) -> UrdfError {
        self.err(Some(self.line(offset)), message)
    }

    /// An error at element `<tag name="NAME">`.
    fn err_of(&self, tag: &str, name: &str, message: impl Into<String>) -> UrdfError {
        self.err(self.find(tag, name).map(|at| self.line(at)), message)
    }
}

/// The value of attribute `key` in an element's attribute text.
fn attr<'t>(attrs: &'t str, key: &str) -> Option<&'t str> {
    let mut rest = attrs;
    while let Some(i) = rest.find(key) {
        let before_ok = i == 0 || rest[..i].ends_with(char::is_whitespace);
        let after = rest[i + key.len()..].trim_start();
        if before_ok {
            if let Some(v) = after.strip_prefix('=') {
                let v = v.trim_start();
                let quote = v.chars().next()?;
                if quote == '"' || quote == '\'' {
                    let v = &v[1..];
                    return v.find(quote).map(|e| &v[..e]);
                }
            }
        }
        rest = &rest[i + key.len()..];
    }
    None
}

/// The URDF's links and joints as a checked tree.
struct Tree<'r> {
    robot: &'r urdf_rs::Robot,
    source: &'r Source<'r>,
    /// Link name → index in `robot.links`.
    link: HashMap<&'r str, usize>,
    /// Link index → the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// Link index → the joints whose parent it is, in file order.
    child_joints: Vec<Vec<usize>>,
    root: usize,
}

fn moving(j: &urdf_rs::Joint) -> bool {
    matches!(j.joint_type, JointType::Revolute | JointType::Continuous)
}

impl<'r> Tree<'r> {
    fn new(robot: &'r urdf_rs::Robot, source: &'r Source<'r>) -> Result<Self, UrdfError> {
        // The names reach the results, a trace's columns, reports and
        // terminals: no control or invisible formatting character.
        let names = std::iter::once(("robot", &robot.name))
            .chain(robot.links.iter().map(|l| ("link", &l.name)))
            .chain(robot.joints.iter().map(|j| ("joint", &j.name)));
        for (tag, name) in names {
            if let Some(c) = crate::names::text::forbidden_char(name) {
                return Err(source.err_of(
                    tag,
                    name,
                    format!(
                        "the {tag} name {name:?} holds {}: a URDF's names have no control characters or invisible formatting characters",
                        crate::names::text::describe(c)
                    ),
                ));
            }
        }
        let mut link = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link.insert(l.name.as_str(), i).is_some() {
                return Err(source.err(
                    source.line_of_nth("link", &l.name, 1),
                    format!(
                        "a second link is named `{}`: URDF link names are unique; rename one",
                        l.name
                    ),
                ));
            }
        }
        let mut joint_names = std::collections::HashSet::new();
        for j in &robot.joints {
            if !joint_names.insert(j.name.as_str()) {
                return Err(source.err(
                    source.line_of_nth("joint", &j.name, 1),
                    format!(
                        "a second joint is named `{}`: URDF joint names are unique; rename one",
                        j.name
                    ),
                ));
            }
        }
        if robot.links.is_empty() {
            return Err(source.err(None, "the robot has no <link>"));
        }
        let mut parent_joint = vec![None; robot.links.len()];
        let mut child_joints = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let find = |name: &str, role: &str| {
                link.get(name).copied().ok_or_else(|| {
                    source.err_of(
                        "joint",
                        &j.name,
                        format!(
                            "joint `{}` names {role} link `{name}`, which the file does not define",
                            j.name
                        ),
                    )
                })
            };
            let p = find(&j.parent.link, "parent")?;
            let c = find(&j.child.link, "child")?;
            if let Some(other) = parent_joint[c] {
                let other: &urdf_rs::Joint = &robot.joints[other];
                return Err(source.err_of("joint", &j.name, format!("link `{}` is the child of two joints (`{}` and `{}`): a URDF is a tree, each link has at most one parent", j.child.link, other.name, j.name)));
            }
            parent_joint[c] = Some(ji);
            child_joints[p].push(ji);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        let names = |ix: &[usize]| {
            ix.iter()
                .map(|&i| format!("`{}`", robot.links[i].name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(source.err(None, "every link is some joint's child: the joints form a cycle, and a URDF is a tree with one root link")),
            many => return Err(source.err(None, format!("{} links have no parent joint ({}): a URDF has one root link; join the others to the tree", many.len(), names(many)))),
        };
        let tree = Tree {
            robot,
            source,
            link,
            parent_joint,
            child_joints,
            root,
        };
        let reached = tree.below(root);
        if reached.contains(&false) {
            let lost: Vec<usize> = (0..robot.links.len()).filter(|&i| !reached[i]).collect();
            return Err(source.err(
                None,
                format!(
                    "the joints between links {} form a cycle: a URDF is a tree",
                    names(&lost)
                ),
            ));
        }
        Ok(tree)
    }

    /// Per link, whether it is at or below `link`.
    fn below(&self, link: usize) -> Vec<bool> {
        let mut reached = vec![false; self.robot.links.len()];
        let mut stack = vec![link];
        while let Some(l) = stack.pop() {
            if std::mem::replace(&mut reached[l], true) {
                continue;
            }
            for &j in &self.child_joints[l] {
                stack.push(self.child_of(j));
            }
        }
        reached
    }

    /// Per link, how many moving joints lie between the root and it (one
    /// pass down the tree: a file may have tens of thousands of links).
    fn moving_above(&self) -> Vec<usize> {
        let mut count = vec![0; self.robot.links.len()];
        let mut stack = vec![self.root];
        while let Some(l) = stack.pop() {
            for &j in &self.child_joints[l] {
                let c = self.child_of(j);
                count[c] = count[l] + usize::from(moving(&self.robot.joints[j]));
                stack.push(c);
            }
        }
        count
    }

    fn child_of(&self, joint: usize) -> usize {
        self.link[self.robot.joints[joint].child.link.as_str()]
    }

    /// The joints from the root down to `link`, in order.
    fn path_to(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut at = link;
        while let Some(j) = self.parent_joint[at] {
            path.push(j);
            at = self.link[self.robot.joints[j].parent.link.as_str()];
        }
        path.reverse();
        path
    }

    fn leaves(&self) -> Vec<usize> {
        (0..self.robot.links.len())
            .filter(|&l| self.child_joints[l].is_empty())
            .collect()
    }

    /// The chain's joints and its tip link.
    fn select(&self, tip_link: Option<&str>) -> Result<(Vec<usize>, usize), UrdfError> {
        let robot = self.robot;
        if let Some(tip) = tip_link {
            let Some(&l) = self.link.get(tip) else {
                let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
                let near = crate::names::hint_among(tip, names.iter().copied());
                return Err(self.source.err(
                    None,
                    format!(
                        "robot.tip_link = `{tip}` is not a link of this file{near} (its links: {})",
                        names.join(", ")
                    ),
                ));
            };
            let chain: Vec<usize> = self
                .path_to(l)
                .into_iter()
                .filter(|&j| moving(&robot.joints[j]))
                .collect();
            return Ok((chain, l));
        }
        let all = robot.joints.iter().filter(|j| moving(j)).count();
        let above = self.moving_above();
        let last = |chain: &[usize]| chain.last().map(|&j| self.child_of(j));
        // The leaf whose path holds every moving joint (as many as there are).
        for leaf in self.leaves() {
            if above[leaf] == all {
                let chain: Vec<usize> = self
                    .path_to(leaf)
                    .into_iter()
                    .filter(|&j| moving(&robot.joints[j]))
                    .collect();
                let tip = last(&chain).map_or(self.root, |end| self.fixed_end(end));
                return Ok((chain, tip));
            }
        }
        let branches: Vec<String> = self
            .leaves()
            .into_iter()
            .filter(|&leaf| above[leaf] > 0)
            .map(|leaf| format!("`{}`", robot.links[leaf].name))
            .collect();
        Err(self.source.err(None, format!("the moving (revolute and continuous) joints do not form one serial chain from the root: they branch to the leaves {}; choose one with robot.tip_link = \"LINK\" (the joints off that chain are then locked at 0)", branches.join(", "))))
    }

    /// The link that fixed joints lead to from `link`, when they lead to
    /// exactly one; `link` otherwise.
    fn fixed_end(&self, link: usize) -> usize {
        let mut at = link;
        loop {
            let fixed: Vec<usize> = self.child_joints[at]
                .iter()
                .copied()
                .filter(|&j| self.robot.joints[j].joint_type == JointType::Fixed)
                .collect();
            match fixed.as_slice() {
                [j] => at = self.child_of(*j),
                _ => return at,
            }
        }
    }

    fn reduce(&self, tip_link: Option<&str>, triangle: bool) -> Result<UrdfArm, UrdfError> {
        let robot = self.robot;
        let src = self.source;
        let (chain, tip) = self.select(tip_link)?;
        if chain.is_empty() {
            return Err(src.err(None, "no revolute or continuous joint leads to the tip: armsweep simulates the revolute joints of an arm"));
        }
        if chain.len() > MAX_DOF {
            return Err(src.err(None, format!("{} moving joints on the chain; armsweep simulates arms of at most {MAX_DOF}: lock some (make them fixed) or pick a shorter chain with robot.tip_link", chain.len())));
        }
        if let Some(j) = chain
            .iter()
            .map(|&j| &robot.joints[j])
            .find(|j| j.mimic.is_some())
        {
            let of = &j.mimic.as_ref().expect("found").joint;
            return Err(src.err_of("joint", &j.name, format!("joint `{}` on the chain mimics joint `{of}` (<mimic>): armsweep drives each chain joint by its own motor; remove the <mimic> to make it a joint of its own, or end the chain before it with robot.tip_link (off the chain it is locked at 0)", j.name)));
        }
        let n = chain.len();
        // Per link: its body (0 = the fixed base) and pose in that body's frame.
        let mut placed: Vec<Option<(usize, Pose)>> = vec![None; robot.links.len()];
        placed[self.root] = Some((0, (IDENTITY, [0.0; 3])));
        let mut joints = Vec::with_capacity(n);
        let mut locked = Vec::new();
        let mut stack = vec![self.root];
        while let Some(l) = stack.pop() {
            let (body, pose) = placed[l].expect("placed before its children");
            for &ji in self.child_joints[l].iter().rev() {
                let j = &robot.joints[ji];
                if !finite(&j.origin.xyz.0) || !finite(&j.origin.rpy.0) {
                    return Err(src.err_of("joint", &j.name, format!("joint `{}` has a non-finite <origin>: give finite xyz [m] and rpy [rad]", j.name)));
                }
                let origin = (rpy(j.origin.rpy.0), j.origin.xyz.0);
                let at_origin = compose(&pose, &origin);
                let c = self.child_of(ji);
                placed[c] = Some(match chain.iter().position(|&k| k == ji) {
                    Some(i) => {
                        debug_assert_eq!(body, i, "chain joints come in order");
                        let axis = unit_axis(j.axis.xyz.0).ok_or_else(|| {
                            src.err_of("joint", &j.name, format!("joint `{}` has the zero axis: give <axis xyz=\"…\"/> a non-zero, finite direction", j.name))
                        })?;
                        let align = align_z(axis);
                        joints.push(JointFrame {
                            rotation: matmul3(&at_origin.0, &align),
                            origin: at_origin.1,
                        });
                        (i + 1, (transpose3(&align), [0.0; 3]))
                    }
                    None => {
                        if j.joint_type != JointType::Fixed {
                            locked.push(ji);
                        }
                        (body, at_origin)
                    }
                });
                stack.push(c);
            }
        }
        let mut sums = vec![InertiaSum::default(); n + 1];
        for (li, link) in robot.links.iter().enumerate() {
            let (body, pose) = placed[li].expect("every link is reached");
            if body == 0 {
                continue;
            }
            let inertial = &link.inertial;
            let m = inertial.mass.value;
            // Mass 0 is a massless frame (panda_link8); that the chain
            // moves some mass at every joint is checked below.
            if let Some(why) = super::inertia::impossible_mass(m) {
                return Err(src.err_of(
                    "link",
                    &link.name,
                    format!("link `{}`'s <mass value>: {why}", link.name),
                ));
            }
            if m == 0.0 {
                continue;
            }
            let i = &inertial.inertia;
            let tensor = [
                [i.ixx, i.ixy, i.ixz],
                [i.ixy, i.iyy, i.iyz],
                [i.ixz, i.iyz, i.izz],
            ];
            if let Some(why) = super::inertia::impossible_inertia(&tensor, triangle) {
                return Err(src.err_of(
                    "link",
                    &link.name,
                    format!("link `{}`'s inertia {why}", link.name),
                ));
            }
            if !finite(&inertial.origin.xyz.0) || !finite(&inertial.origin.rpy.0) {
                return Err(src.err_of("link", &link.name, format!("link `{}` has a non-finite <inertial><origin>: give finite xyz [m] and rpy [rad]", link.name)));
            }
            let frame = compose(&pose, &(rpy(inertial.origin.rpy.0), inertial.origin.xyz.0));
            let rotated = matmul3(&matmul3(&frame.0, &tensor), &transpose3(&frame.0));
            sums[body].add(m, frame.1, &rotated);
        }
        let mut bodies = Vec::with_capacity(n);
        for (i, sum) in sums.iter().enumerate().skip(1) {
            let body = sum.body();
            let values = body.com.iter().chain(body.inertia.iter().flatten());
            if !body.mass.is_finite() || !values.copied().all(f64::is_finite) {
                let link = &robot.links[self.child_of(chain[i - 1])].name;
                return Err(src.err_of("link", link, format!("link `{link}`, with the links fixed to it, has a mass, centre of mass or inertia too large to compute (not finite): check their <mass> and the <origin> values between them")));
            }
            bodies.push(body);
        }
        let (tip_body, tip_pose) = placed[tip].expect("the tip is reached");
        if !joints.iter().all(|f| finite(&f.origin)) || !finite(&tip_pose.1) {
            return Err(src.err(None, "the joints' <origin> values add up to a position too large to compute (not finite): give origins in metres"));
        }
        if tip_body != n {
            return Err(src.err_of(
                "link",
                &robot.links[tip].name,
                format!(
                    "robot.tip_link = `{}` does not move with the last chain joint",
                    robot.links[tip].name
                ),
            ));
        }
        let mut limits = Vec::with_capacity(n);
        for &ji in &chain {
            let j = &robot.joints[ji];
            let l = &j.limit;
            let values = [l.lower, l.upper, l.effort, l.velocity];
            // urdf-rs gives zeros for a missing <limit>.
            if values.iter().all(|v| *v == 0.0) {
                limits.push(None);
                continue;
            }
            // A continuous joint has no position limits: missing (urdf-rs
            // reads 0 and 0) or infinite ones are ±inf.
            let continuous = j.joint_type == JointType::Continuous;
            let (lower, upper) = if continuous
                && ((l.lower == 0.0 && l.upper == 0.0)
                    || l.lower.is_infinite()
                    || l.upper.is_infinite())
            {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (l.lower, l.upper)
            };
            if values.iter().any(|v| v.is_nan())
                || !l.effort.is_finite()
                || !l.velocity.is_finite()
                || !(continuous || lower.is_finite() && upper.is_finite())
                || lower > upper
            {
                return Err(src.err_of("joint", &j.name, format!("joint `{}` has <limit lower=\"{}\" upper=\"{}\">: give finite limits with lower <= upper (only a continuous joint may leave them out)", j.name, armsweep_core::shown(l.lower), armsweep_core::shown(l.upper))));
            }
            limits.push(Some(JointLimit {
                lower,
                upper,
                effort: l.effort,
                velocity: l.velocity,
            }));
        }
        let masses: Vec<f64> = bodies.iter().map(|b| b.mass).collect();
        let chain_model = Chain::from_frames(
            joints,
            bodies,
            vec![0.0; n],
            [0.0, 0.0, -GRAVITY],
            tip_pose.1,
        );
        let start: Vec<f64> = limits
            .iter()
            .map(|l| match l {
                Some(l) if l.lower.is_finite() && l.upper.is_finite() => 0.5 * (l.lower + l.upper),
                _ => 0.0,
            })
            .collect();
        if let Some(k) = super::inertia::singular_joint(&chain_model, &start) {
            let j = &robot.joints[chain[k]];
            if masses[k..].iter().all(|&m| m == 0.0) {
                let link = &j.child.link;
                return Err(src.err_of("link", link, format!("link `{link}`, moved by joint `{}`, has no mass (no <inertial> on it, on the links fixed to it or after it), so the arm's mass matrix is singular: add <inertial> with <origin xyz rpy/>, <mass value/> and <inertia ixx ixy ixz iyy iyz izz/>", j.name)));
            }
            return Err(src.err_of("joint", &j.name, format!("the arm's mass matrix is singular at the start pose (the middle of each joint's limits): joint `{}` moves no mass or inertia about its axis that the joints before it do not (the links it moves, with the links fixed to them, are massless or point masses on its axis); give link `{}` or a link after it <inertial> with mass and inertia about that axis, or make the joint fixed", j.name, j.child.link)));
        }
        Ok(UrdfArm {
            name: robot.name.clone(),
            joint_names: chain
                .iter()
                .map(|&j| robot.joints[j].name.clone())
                .collect(),
            chain: chain_model,
            limits,
            locked: {
                locked.sort_unstable();
                locked
                    .iter()
                    .map(|&j| robot.joints[j].name.clone())
                    .collect()
            },
            tip_link: robot.links[tip].name.clone(),
        })
    }
}

/// A rigid pose: rotation and origin in the enclosing frame.
type Pose = (Mat3, [f64; 3]);

/// `a · b`.
fn compose(a: &Pose, b: &Pose) -> Pose {
    let p = mat_vec(&a.0, b.1);
    (
        matmul3(&a.0, &b.0),
        [a.1[0] + p[0], a.1[1] + p[1], a.1[2] + p[2]],
    )
}

/// URDF's roll-pitch-yaw: `Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy([r, p, y]: [f64; 3]) -> Mat3 {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

fn finite(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The unit vector along `a`; `None` for the exact zero or a non-finite
/// component. Where the squares would leave f64's range (`1e-200 0 0`,
/// `1e200 0 0`), `a` is first scaled by its largest component.
fn unit_axis(a: [f64; 3]) -> Option<[f64; 3]> {
    if !finite(&a) {
        return None;
    }
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if norm.is_normal() && norm.is_finite() && norm > 1e-100 && norm < 1e100 {
        return Some([a[0] / norm, a[1] / norm, a[2] / norm]);
    }
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        return None;
    }
    let b = a.map(|v| v / scale);
    let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    Some(b.map(|v| v / norm))
}

/// A rotation taking ẑ to the unit vector `a` (the identity for ẑ; exact
/// zeros and ones for the coordinate axes).
fn align_z(a: [f64; 3]) -> Mat3 {
    let s = (a[0] * a[0] + a[1] * a[1]).sqrt();
    if s == 0.0 {
        return if a[2] > 0.0 {
            IDENTITY
        } else {
            [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
        };
    }
    // Rodrigues about k = ẑ × a / s, with cos = a_z and sin = s.
    let (kx, ky) = (-a[1] / s, a[0] / s);
    let (c, v) = (a[2], 1.0 - a[2]);
    [
        [c + kx * kx * v, kx * ky * v, ky * s],
        [kx * ky * v, c + ky * ky * v, -kx * s],
        [-ky * s, kx * s, c],
    ]
}

/// Mass, first moment and inertia about the body's origin, accumulated.
#[derive(Clone, Copy, Default)]
struct InertiaSum {
    mass: f64,
    moment: [f64; 3],
    at_origin: Mat3,
}

impl InertiaSum {
    /// Adds mass `m` with its centre at `com` and inertia `about_com`.
    fn add(&mut self, m: f64, com: [f64; 3], about_com: &Mat3) {
        self.mass += m;
        for k in 0..3 {
            self.moment[k] += m * com[k];
            for l in 0..3 {
                self.at_origin[k][l] += about_com[k][l];
            }
        }
        add_point_inertia(&mut self.at_origin, m, com);
    }

    fn body(&self) -> Body {
        if self.mass == 0.0 {
            return Body {
                mass: 0.0,
                com: [0.0; 3],
                inertia: [[0.0; 3]; 3],
            };
        }
        let com = self.moment.map(|v| v / self.mass);
        let mut inertia = self.at_origin;
        add_point_inertia(&mut inertia, -self.mass, com);
        Body {
            mass: self.mass,
            com,
            inertia,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn align_z_takes_z_to_the_axis_and_is_a_rotation() {
        for a in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.6, 0.0, 0.8],
            [0.36, 0.48, -0.8],
        ] {
            let r = align_z(a);
            let z = mat_vec(&r, [0.0, 0.0, 1.0]);
            for k in 0..3 {
                assert!((z[k] - a[k]).abs() < 1e-15, "{a:?} -> {z:?}");
            }
            let rrt = matmul3(&r, &transpose3(&r));
            for i in 0..3 {
                for j in 0..3 {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((rrt[i][j] - want).abs() < 1e-15, "{a:?}");
                }
            }
        }
        let y = align_z([0.0, 1.0, 0.0]);
        assert!(
            y.iter().flatten().all(|v| [0.0, 1.0, -1.0].contains(v)),
            "{y:?}"
        );
    }

    #[test]
    fn attributes_and_lines_are_found_outside_comments() {
        let text =
            "<robot name=\"r\">\n<!-- <link name=\"a\"/> -->\n<link name=\"a\">\n</link>\n</robot>";
        let s = Source::new(text, "t.urdf").unwrap();
        assert_eq!(s.find("link", "a").map(|at| s.line(at)), Some(3));
        assert_eq!((s.line(0), s.line(16), s.line(17)), (1, 1, 2));
        assert_eq!(attr(" name='x' type=\"fixed\"", "type"), Some("fixed"));
        assert_eq!(attr(" xname=\"x\" name=\"y\"", "name"), Some("y"));
    }

    fn refusal(text: &str) -> String {
        parse(text, "t.urdf", None).unwrap_err().to_string()
    }

    #[test]
    fn nesting_and_element_count_are_bounded_before_a_tree_is_built() {
        let deep = format!(
            "<robot name=\"r\">\n{}{}</robot>",
            "<a>".repeat(20_000),
            "</a>".repeat(20_000)
        );
        let e = refusal(&deep);
        assert!(
            e.starts_with("t.urdf:2: elements nest more than 100 deep"),
            "{e}"
        );
        // At the bound, urdf-rs reads it on a small stack (a GUI worker's
        // is 2 MiB) and the file is refused for what it lacks.
        let at_bound = format!(
            "<robot name=\"r\">{}{}</robot>",
            "<a>".repeat(MAX_DEPTH - 1),
            "</a>".repeat(MAX_DEPTH - 1)
        );
        let e = std::thread::Builder::new()
            .stack_size(512 << 10)
            .spawn(move || refusal(&at_bound))
            .unwrap()
            .join()
            .unwrap();
        assert!(e.contains("has no <link>"), "{e}");
        let many = format!(
            "<robot name=\"r\">\n{}</robot>",
            "<a/>\n".repeat(MAX_ELEMENTS)
        );
        let e = refusal(&many);
        assert!(
            e.starts_with(&format!(
                "t.urdf:{}: the file has more than 100000 elements",
                MAX_ELEMENTS + 1
            )),
            "{e}"
        );
    }

    #[test]
    fn what_is_not_well_formed_xml_is_refused_at_its_line() {
        // 500,000 unclosed openings: one pass, refused at the first.
        let unclosed = format!("<robot name=\"r\">\n{}", "<joint \n".repeat(500_000));
        let e = refusal(&unclosed);
        assert!(e.starts_with("t.urdf:2: not well-formed XML"), "{e}");
        let e = refusal("<robot name=\"r\">\n<link name=\"a\">\n</robot>");
        assert!(e.starts_with("t.urdf:3: not well-formed XML"), "{e}");
        // A xacro element is named at its line; one in a comment is no element.
        let e = refusal(
            "<robot name=\"r\">\n<!-- <xacro:x/> -->\n<xacro:include filename=\"a\"/>\n</robot>",
        );
        assert!(e.starts_with("t.urdf:3: this is a xacro file"), "{e}");
        let e = refusal("<robot name=\"r\">\n<!-- <xacro:x/> -->\n</robot>");
        assert!(e.contains("has no <link>"), "{e}");
    }
}
