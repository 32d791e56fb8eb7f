//! Which real-world URDF files load and which are refused, through the
//! binary (`armsweep simulate --set robot=FILE`): docs/model.md section 11.
//! Each refusal exits 2 and names the file's line; each acceptance runs.

mod common;
use common::{armsweep, fresh_dir, stderr};

/// A two-joint arm; `extra` goes on line 23, before `</robot>`.
const ARM: &str = r#"<robot name="a">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>
  EXTRA
</robot>
"#;

/// The arm with `from` replaced by `to` (each must occur) and `extra`.
fn arm(edits: &[(&str, &str)], extra: &str) -> String {
    let mut text = ARM.replace("EXTRA", extra);
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    text
}

/// Writes `text` as `name` in a fresh folder and simulates it: the exit
/// code and standard error.
fn simulate(test: &str, name: &str, text: &str) -> (Option<i32>, String) {
    let dir = fresh_dir("urdf-acceptance", test);
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let o = armsweep(&["simulate", "--set", &format!("robot={}", path.display())]);
    let _ = std::fs::remove_dir_all(&dir);
    (o.status.code(), stderr(&o))
}

fn loads(test: &str, text: &str) {
    let (code, err) = simulate(test, "arm.urdf", text);
    assert_eq!(code, Some(0), "{err}");
}

/// Refused with exit 2 at `arm.urdf:LINE:`, the message holding `words`.
fn refused(test: &str, text: &str, line: usize, words: &[&str]) {
    let (code, err) = simulate(test, "arm.urdf", text);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(&format!("arm.urdf:{line}:")), "{err}");
    for w in words {
        assert!(err.contains(w), "{w:?} in {err}");
    }
}

#[test]
fn the_arm_loads() {
    loads("plain", &arm(&[], ""));
}

#[test]
fn a_point_mass_tool_link_loads() {
    let tool = r#"<joint name="tool" type="fixed"><parent link="l2"/><child link="a_tool_link"/><origin xyz="0.2 0 0"/></joint>
  <link name="a_tool_link"><inertial><mass value="0.2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#;
    loads("tool", &arm(&[], tool));
    // A hobby arm whose last link is a point mass off the joint's axis.
    loads(
        "point-link",
        &arm(
            &[(
                r#"ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001""#,
                r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
            )],
            "",
        ),
    );
}

#[test]
fn a_zero_inertia_force_torque_sensor_frame_loads() {
    let ft = r#"<joint name="ft" type="fixed"><parent link="l2"/><child link="wrist_ft_link"/></joint>
  <link name="wrist_ft_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#;
    loads("ft", &arm(&[], ft));
}

#[test]
fn a_negative_mass_is_refused() {
    refused(
        "negative-mass",
        &arm(&[(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#)], ""),
        19,
        &["`l2`", "must be positive"],
    );
}

#[test]
fn a_negative_principal_moment_is_refused() {
    refused(
        "negative-moment",
        &arm(
            &[(r#"ixx="0.002" ixy="0""#, r#"ixx="0.002" ixy="0.01""#)],
            "",
        ),
        19,
        &["`l2`", "not positive definite", "negative"],
    );
}

#[test]
fn a_triangle_inequality_break_is_refused() {
    refused(
        "triangle",
        &arm(&[(r#"izz="0.001""#, r#"izz="0.01""#)], ""),
        19,
        &["`l2`", "triangle inequality", "raise the smaller moments"],
    );
}

#[test]
fn a_chain_whose_mass_matrix_is_singular_is_refused_naming_the_joint() {
    // l2 is a point mass on j2's axis: j2 moves nothing.
    let text = arm(
        &[
            (
                r#"<origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>"#,
                r#"<origin xyz="0 0 0" rpy="0 0 0"/><mass value="1"/>"#,
            ),
            (
                r#"ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001""#,
                r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
            ),
        ],
        "",
    );
    refused(
        "singular",
        &text,
        13,
        &["singular", "joint `j2`", "give link `l2`"],
    );
}

#[test]
fn every_non_finite_number_is_refused_at_its_line() {
    let cases: &[(&str, &str, usize)] = &[
        (
            r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 nan 0.1" rpy="0 0 0"/>"#,
            5,
        ),
        (
            r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 0 0.1" rpy="0 inf 0"/>"#,
            5,
        ),
        (
            r#"<origin xyz="0 0 0.1" rpy="0 0 0"/><mass"#,
            r#"<origin xyz="NaN 0 0.1" rpy="0 0 0"/><mass"#,
            10,
        ),
        (r#"<mass value="2"/>"#, r#"<mass value="NaN"/>"#, 10),
        (r#"<mass value="2"/>"#, r#"<mass value="1e400"/>"#, 10),
        (r#"iyy="0.02""#, r#"iyy="-inf""#, 11),
        (r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 nan"/>"#, 6),
        (
            r#"effort="10" velocity="3"/>"#,
            r#"effort="10" velocity="NaN"/>"#,
            7,
        ),
        (
            r#"lower="-2" upper="2" effort="10""#,
            r#"lower="-2" upper="2" effort="inf""#,
            7,
        ),
        (r#"lower="-2" upper="2""#, r#"lower="nan" upper="2""#, 7),
    ];
    for (k, (from, to, line)) in cases.iter().enumerate() {
        refused(
            &format!("nan{k}"),
            &arm(&[(from, to)], ""),
            *line,
            &["non-finite"],
        );
    }
    // ±inf position limits on a revolute joint are refused with the joint.
    refused(
        "inf-revolute",
        &arm(
            &[(r#"lower="-2" upper="2""#, r#"lower="-inf" upper="inf""#)],
            "",
        ),
        3,
        &["`j1`", "only a continuous joint"],
    );
}

#[test]
fn two_joints_or_two_links_of_one_name_are_refused_at_the_second() {
    let joint = r#"<joint name="j2" type="fixed"><parent link="l2"/><child link="l3"/></joint><link name="l3"/>"#;
    refused(
        "dup-joint",
        &arm(&[], joint),
        23,
        &["second joint is named `j2`"],
    );
    refused(
        "dup-link",
        &arm(&[], r#"<link name="l1"/>"#),
        23,
        &["second link is named `l1`"],
    );
}

#[test]
fn a_mimic_joint_on_the_chain_is_refused_and_off_it_is_locked() {
    refused(
        "mimic",
        &arm(
            &[(
                r#"<axis xyz="0 1 0"/>"#,
                r#"<axis xyz="0 1 0"/><mimic joint="j1"/>"#,
            )],
            "",
        ),
        13,
        &["`j2`", "mimics joint `j1`"],
    );
    // A mimicking finger off the chain (ending at l2) is locked.
    let finger = r#"<joint name="f" type="revolute"><parent link="l2"/><child link="finger"/><axis xyz="1 0 0"/><mimic joint="j2"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint><link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>"#;
    let arm =
        armsweep_study::robots::urdf::parse(&arm(&[], finger), "arm.urdf", Some("l2")).unwrap();
    assert_eq!(arm.joint_names, ["j1", "j2"]);
    assert_eq!(arm.locked, ["f"]);
}

#[test]
fn a_continuous_joint_without_position_limits_loads() {
    let limit = r#"<limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <link name="l2">"#;
    for (k, given) in [
        "",
        r#"<limit effort="10" velocity="3"/>"#,
        r#"<limit lower="-inf" upper="inf" effort="10" velocity="3"/>"#,
    ]
    .iter()
    .enumerate()
    {
        let text = arm(
            &[
                (
                    r#"<joint name="j2" type="revolute">"#,
                    r#"<joint name="j2" type="continuous">"#,
                ),
                (limit, &format!("{given}\n  </joint>\n  <link name=\"l2\">")),
            ],
            "",
        );
        loads(&format!("continuous{k}"), &text);
        let a = armsweep_study::robots::urdf::parse(&text, "arm.urdf", None).unwrap();
        assert!(
            a.limits[1].is_none_or(|l| l.lower == f64::NEG_INFINITY && l.upper == f64::INFINITY),
            "{:?}",
            a.limits[1]
        );
    }
}

#[test]
fn a_tiny_or_huge_axis_is_the_same_direction() {
    let unit = armsweep_study::robots::urdf::parse(&arm(&[], ""), "arm.urdf", None).unwrap();
    for axis in ["0 1e-200 0", "0 1e200 0", "0 5e-324 0", "0 1.7e308 0"] {
        let text = arm(
            &[(r#"<axis xyz="0 1 0"/>"#, &format!("<axis xyz=\"{axis}\"/>"))],
            "",
        );
        let scaled = armsweep_study::robots::urdf::parse(&text, "arm.urdf", None).unwrap();
        assert_eq!(scaled.chain, unit.chain, "{axis}");
    }
    loads(
        "huge-axis",
        &arm(
            &[(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 1e200 0"/>"#)],
            "",
        ),
    );
    refused(
        "zero-axis",
        &arm(&[(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#)], ""),
        13,
        &["zero axis"],
    );
}

#[test]
fn a_xacro_file_gets_the_xacro_hint_and_dot_urdf_in_capitals_loads() {
    for name in ["arm.urdf.xacro", "arm.xacro"] {
        let (code, err) = simulate(name, name, &arm(&[], ""));
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("xacro file, not URDF") && err.contains("expand it"),
            "{err}"
        );
        assert!(!err.contains("unknown robot"), "{err}");
    }
    let (code, err) = simulate("capitals", "ARM.URDF", &arm(&[], ""));
    assert_eq!(code, Some(0), "{err}");
}

/// A study's `[robot]` table (DH) with `link2` as its second link.
fn dh_study(link2: &str) -> String {
    format!(
        r#"[study]
name = "own"

[robot]
name = "my2dh"
kind = "dh_standard"
links = [
  {{ a = 0.4, alpha = 1.5707963267948966, d = 0.3, mass = 4.0, com = [-0.2, 0.0, 0.0], inertia = [0.02, 0.06, 0.06] }},
  {link2},
]

[motors]
ra = 1.0
la = 2e-3
ki = 0.2
kb = 0.2
jm = 2e-4
bm = 1e-4
gear_ratio = 30
vmax = 48
"#
    )
}

/// `armsweep run` of `text` as a study: exit code and standard error.
fn run_dh(test: &str, text: &str) -> (Option<i32>, String) {
    let dir = fresh_dir("urdf-acceptance", test);
    let o = common::run_study(&dir.join("s.toml"), text, &dir.join("out"));
    let _ = std::fs::remove_dir_all(&dir);
    (o.status.code(), stderr(&o))
}

#[test]
fn a_robot_table_follows_the_same_rule() {
    // A point-mass last link off its joint's axis loads.
    let (code, err) = run_dh(
        "table-point",
        &dh_study("{ a = 0.3, alpha = 0.0, d = 0.0, mass = 2.0, com = [-0.15, 0.0, 0.0], inertia = [0.0, 0.0, 0.0] }"),
    );
    assert_eq!(code, Some(0), "{err}");
    // A point mass on the last joint's axis moves nothing: refused naming it.
    let (code, err) = run_dh(
        "table-singular",
        &dh_study("{ a = 0.0, alpha = 0.0, d = 0.0, mass = 2.0, com = [0.0, 0.0, 0.0], inertia = [0.0, 0.0, 0.0] }"),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("joint 2 moves no mass"), "{err}");
    // A negative principal moment, as in a URDF.
    let (code, err) = run_dh(
        "table-negative",
        &dh_study("{ a = 0.3, alpha = 0.0, d = 0.0, mass = 2.0, com = [-0.15, 0.0, 0.0], inertia = [[0.01, 0.02, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]] }"),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("not positive definite or semidefinite"),
        "{err}"
    );
}
