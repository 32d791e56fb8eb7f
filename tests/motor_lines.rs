//! Each joint's motor as a case uses it (`simulate`'s `motor:` lines, the
//! JSON's `motors`, the GUI): catalogue name or not, constants in SI with
//! the catalogue's own units beside them, gear ratio, supply, ratings.

mod common;
use common::{armsweep, stdout};

fn lines(args: &[&str]) -> Vec<String> {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    let text = stdout(&armsweep(&all));
    let out: Vec<String> = text
        .lines()
        .filter_map(|l| l.strip_prefix("motor: "))
        .map(str::to_string)
        .collect();
    // The JSON carries the same lines.
    all.push("--json");
    let json: serde_json::Value = serde_json::from_str(&stdout(&armsweep(&all))).unwrap();
    let from_json: Vec<String> = json["motors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap().to_string())
        .collect();
    assert_eq!(out, from_json);
    out
}

#[test]
fn a_datasheet_catalogues_motor_is_shown_in_its_own_units_beside_si() {
    let got = lines(&[
        "--set",
        "motor.catalog=motors/datasheet.csv",
        "--set",
        "motor.model=M-60,M-120",
    ]);
    assert_eq!(
        got,
        [
            "j1 M-60: Ra 3 ohm (3000 mOhm), La 0.003 H (3 mH), Ki 0.12 N m/A (120 mNm/A), Kb 0.12 V s/rad (kn 79.5775 rpm/V), Jm 3e-5 kg m^2 (300 g cm^2), Bm 2e-5 N m s/rad (0.02 mNm s/rad), gear ratio 30, supply 48 V (at the joint: stall torque 57.6 N m, no-load speed 13.3333 rad/s), i_cont 2.5 A, i_peak 20 A",
            "j2 M-120: Ra 1.6 ohm (1600 mOhm), La 0.002 H (2 mH), Ki 0.18 N m/A (180 mNm/A), Kb 0.18 V s/rad (kn 53.0516 rpm/V), Jm 8e-5 kg m^2 (800 g cm^2), Bm 4e-5 N m s/rad (0.04 mNm s/rad), gear ratio 30, supply 48 V (at the joint: stall torque 162 N m, no-load speed 8.88889 rad/s), i_cont 4 A, i_peak 35 A",
        ]
    );
    // The SI catalogue's header units are SI's own: nothing beside.
    let si = lines(&[
        "--set",
        "motor.catalog=motors/illustrative.csv",
        "--set",
        "motor.model=M-60",
    ]);
    assert!(
        si[0].starts_with("j1 M-60: Ra 3 ohm, La 0.003 H, Ki 0.12 N m/A, Kb 0.12 V s/rad, Jm"),
        "{}",
        si[0]
    );
}

#[test]
fn default_motors_say_so_and_ideal_actuators_have_none() {
    let ur5 = lines(&["--set", "robot=robots/ur5/ur5.urdf"]);
    assert_eq!(ur5.len(), 6);
    assert!(
        ur5[0].starts_with("shoulder_pan_joint (not from a catalogue): Ra ")
            && ur5[0].contains("supply 48 V (at the joint: stall torque ")
            && ur5[0].ends_with("rad/s), i_cont not rated, i_peak not rated"),
        "{}",
        ur5[0]
    );
    assert!(lines(&["--set", "actuator=ideal"]).is_empty());
}
