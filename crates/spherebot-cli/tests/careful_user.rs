//! What a careful user trips over: keys that change nothing, results that
//! mislead, messages that blame the wrong key or print 300 digits. Each test
//! is named after the defect it guards.

mod common;

use common::{dir_with, repo_file, spherebot_in, stderr, temp_dir};
use std::io::Write;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// Exit code 1 and exactly one stderr line, which contains every `needle`.
fn assert_one_line_error(o: &Output, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    for needle in needles {
        assert!(e.contains(needle), "{needle:?} not in {e}");
    }
}

/// `check` of `text` (written as s.toml in a fresh folder) with `extra` options.
fn check(text: &str, extra: &[&str]) -> Output {
    let dir = temp_dir("careful-check");
    std::fs::write(dir.join("s.toml"), text).unwrap();
    let mut args = vec!["check", "--scenario", "s.toml"];
    args.extend_from_slice(extra);
    spherebot_in(&dir, &args)
}

/// The notes on stderr (lines starting `note:`).
fn notes(o: &Output) -> Vec<String> {
    stderr(o)
        .lines()
        .filter(|l| l.starts_with("note: "))
        .map(String::from)
        .collect()
}

#[test]
fn estimation_keys_without_enabled_are_named() {
    let o = check("duration = 0.1\n[estimation]\ngyro_noise = 0.01\n", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o);
    assert_eq!(n.len(), 1, "{n:?}");
    assert!(
        n[0].contains("estimation.gyro_noise has no effect") && n[0].contains("enabled = true"),
        "{n:?}"
    );
    // Turned on, it is used: no note.
    let on = check(
        "duration = 0.1\n[hardware]\n[estimation]\nenabled = true\ngyro_noise = 0.01\n",
        &[],
    );
    assert!(on.status.success(), "{}", stderr(&on));
    assert!(notes(&on).is_empty(), "{:?}", notes(&on));
    // The servo model's lag acts only on a modelled servo.
    let ideal = check(
        "duration = 0.1\n[estimation]\nenabled = true\nservo_time_constant = 0.0\n",
        &[],
    );
    assert!(ideal.status.success(), "{}", stderr(&ideal));
    let n = notes(&ideal);
    assert!(
        n.len() == 1
            && n[0].contains("estimation.servo_time_constant has no effect")
            && n[0].contains("[hardware]"),
        "{n:?}"
    );
    let modelled = check(
        "duration = 0.1\n[hardware]\n[estimation]\nenabled = true\nservo_time_constant = 0.0\n",
        &[],
    );
    assert!(notes(&modelled).is_empty(), "{:?}", notes(&modelled));
}

#[test]
fn three_d_keys_on_the_decoupled_plant_are_named() {
    let o = check(
        "duration = 0.1\n[robot.inertia]\nyoke_mass = 0.1\n[plant]\nobserve = \"sensors\"\nmotor_friction = 0.01\n",
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o).join("\n");
    for key in [
        "robot.inertia.yoke_mass",
        "plant.observe",
        "plant.motor_friction",
    ] {
        assert!(
            n.contains(&format!("{key} has no effect")) && n.contains("3D plant"),
            "{key}: {n}"
        );
    }
}

#[test]
fn a_gain_override_the_controller_does_not_use_is_named() {
    let o = check("duration = 0.1\n[controller.overrides]\nkp = 3\n", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o).join("\n");
    assert!(
        n.contains("controller.overrides.kp has no effect") && n.contains("UESMC does not use kp"),
        "{n}"
    );
}

#[test]
fn nnsmc_with_the_robust_preset_names_the_part_it_does_not_use() {
    let o = check(
        "duration = 0.1\n",
        &["--controller", "nnsmc", "--gains", "robust"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o).join("\n");
    assert!(
        n.contains("--gains robust")
            && n.contains("NNSMC reads only part")
            && n.contains("two_component_ue")
            && n.contains("n2"),
        "{n}"
    );
    // UESMC reads all of it: no note.
    let o = check("duration = 0.1\n", &["--gains", "robust"]);
    assert!(notes(&o).is_empty(), "{:?}", notes(&o));
}

#[test]
fn sweeping_a_key_with_no_effect_is_refused() {
    let dir = temp_dir("careful-sweep-ineffective");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.05\n[sweep]\n\"robot.inertia.yoke_mass\" = { uniform = [0.0, 0.5] }\n",
    )
    .unwrap();
    let o = spherebot_in(
        &dir,
        &["sweep", "--scenario", "s.toml", "--runs", "2", "--out", "o"],
    );
    assert_one_line_error(
        &o,
        &["robot.inertia.yoke_mass", "has no effect", "3D plant"],
    );
    assert!(!dir.join("o/runs.csv").exists());
}

#[test]
fn tuning_a_gain_the_controller_does_not_use_is_refused() {
    let dir = temp_dir("careful-tune-kp");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    )
    .unwrap();
    let o = spherebot_in(
        &dir,
        &[
            "tune",
            "--scenario",
            "s.toml",
            "--tune",
            "kp=10:1:100",
            "--runs",
            "2",
            "--iterations",
            "1",
            "--out",
            "t",
        ],
    );
    assert_one_line_error(&o, &["--tune kp", "UESMC does not use kp"]);
    assert!(!dir.join("t/tune.json").exists());
}

/// On the 3D plant UESMC with the paper's gains falls at about 1.08 s, and
/// its iae_x1, integrated over that second only, was the table's best.
#[test]
fn summary_marks_diverged_runs_and_sets_their_metrics_apart() {
    let dir = temp_dir("careful-summary-diverged");
    let o = spherebot_in(
        &dir,
        &[
            "reproduce",
            "--plant",
            "3d",
            "--duration",
            "1.5",
            "--out",
            "r",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.join("r/summary.md")).unwrap();
    let paper = &md[md.find("## Gains: `paper`").unwrap()..];
    let paper = &paper[..paper[1..].find("## ").map_or(paper.len(), |i| i + 1)];
    let header = paper.lines().find(|l| l.starts_with("| metric")).unwrap();
    assert!(header.contains("UESMC ✗ diverged at 1.0"), "{header}");
    let iae = paper.lines().find(|l| l.starts_with("| `iae_x1`")).unwrap();
    let cells: Vec<&str> = iae.split('|').map(str::trim).collect();
    // | `iae_x1` | UESMC | NNSMC | PID |: the diverged cell in parentheses.
    assert!(
        cells[2].starts_with('(') && cells[2].ends_with(')'),
        "{iae}"
    );
    assert!(paper.contains("not comparable"), "{paper}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r/summary.json")).unwrap())
            .unwrap();
    let diverged: Vec<&str> = json["diverged"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert!(diverged.contains(&"paper/uesmc"), "{diverged:?}");
    // The figures mark the diverged runs in their legends.
    let svg = std::fs::read_to_string(dir.join("r/figures/paper/fig6_shell_tracking.svg")).unwrap();
    assert!(
        svg.contains("UESMC (diverged at 1.0"),
        "no divergence in the legend"
    );
}

/// `reproduce`'s figures were titled "(paper gains)" over PID and LQI,
/// which read none of the preset: the title names whose gains they are.
#[test]
fn figures_of_pid_and_lqi_are_not_titled_with_a_preset() {
    let dir = temp_dir("careful-figure-titles");
    let o = run_line(&dir, "reproduce --duration 0.05 --out r");
    assert!(o.status.success(), "{}", stderr(&o));
    for (file, title) in [
        (
            "paper/fig6_shell_tracking.svg",
            "(paper gains for UESMC, NNSMC)",
        ),
        (
            "corrected/fig7_balance_pendulum.svg",
            "(corrected gains for UESMC, NNSMC)",
        ),
        ("robust/torques.svg", "(robust gains for UESMC, NNSMC)"),
    ] {
        let svg = std::fs::read_to_string(dir.join("r/figures").join(file)).unwrap();
        assert!(svg.contains(title), "{file}: the title names whose gains");
        assert!(
            !svg.contains("paper gains)") && !svg.contains("robust gains)"),
            "{file}"
        );
    }
}

/// The scenario comes through a named pipe, which can be read once: the
/// run and its hash must both come from that one read (before, `simulate`
/// read the file three times and hashed the last read).
#[cfg(unix)]
#[test]
fn metrics_hash_is_of_the_bytes_that_were_run() {
    let dir = temp_dir("careful-hash-once");
    let text = "name = \"once\"\nduration = 0.05\n";
    // The hash of the same bytes from a plain file.
    std::fs::write(dir.join("plain.toml"), text).unwrap();
    let plain = spherebot_in(
        &dir,
        &["simulate", "--scenario", "plain.toml", "--out", "plain"],
    );
    assert!(plain.status.success(), "{}", stderr(&plain));
    let hash = |out: &str| -> serde_json::Value {
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(out).join("metrics.json")).unwrap(),
        )
        .unwrap();
        m["provenance"]["scenario"]["sha256"].clone()
    };
    let expected = hash("plain");
    assert!(expected.is_string(), "{expected}");

    let o = from_a_pipe(
        &dir,
        "simulate --scenario pipe.toml --out piped",
        text,
        "simulate waited for a second read of its scenario",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(hash("piped"), expected);
}

#[test]
fn simulate_exits_3_when_the_controller_held_every_sample() {
    let dir = temp_dir("careful-held");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.1\n[reference]\nvelocity = 1e300\n",
    )
    .unwrap();
    let o = spherebot_in(&dir, &["simulate", "--scenario", "s.toml", "--out", "o"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("every sample"), "{}", stderr(&o));
    // The files are written, as for a run that diverged.
    assert!(dir.join("o/metrics.json").exists());
    // A run that holds at some samples only still succeeds.
    let ok = spherebot_in(
        &dir,
        &[
            "simulate",
            "--scenario",
            &repo_file("scenarios/open-loop.toml").display().to_string(),
            "--out",
            "ok",
        ],
    );
    assert!(ok.status.success(), "{}", stderr(&ok));
}

#[test]
fn a_cross_check_blames_the_key_written_and_gives_the_figures() {
    // 1 V is inside the rated voltage's range, but no 1 V motor with the
    // default's other figures gives its stall torque.
    let o = check("[hardware.motor]\nrated_voltage = 1\n", &[]);
    assert_one_line_error(
        &o,
        &[
            "s.toml:2: hardware.motor.rated_voltage:",
            "gearbox efficiency",
            "(got 1)",
        ],
    );
    assert!(!stderr(&o).contains("stall_torque:"), "{}", stderr(&o));
    // 1e-300 V is outside it: the range, not the cross-check.
    let o = check("[hardware.motor]\nrated_voltage = 1e-300\n", &[]);
    assert_one_line_error(
        &o,
        &[
            "s.toml:2: hardware.motor.rated_voltage:",
            "[1, 60] V",
            "(got 1e-300)",
        ],
    );
}

#[test]
fn no_message_prints_300_digits() {
    for (text, got) in [
        ("[robot]\nshell_mass = -1e300\n", "(got -1e300)"),
        ("[sensor]\nangle_noise = -1e-320\n", "(got -1e-320)"),
        ("[controller]\ncomputation_delay = 1e300\n", "(got 1e300)"),
    ] {
        let o = check(text, &[]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains(got), "{got:?} not in {e}");
        assert!(e.len() < 300, "{e}");
    }
}

#[test]
fn tune_with_a_tiny_finite_gain_reports_no_nan() {
    let dir = temp_dir("careful-tune-tiny");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    )
    .unwrap();
    let o = spherebot_in(
        &dir,
        &[
            "tune",
            "--scenario",
            "s.toml",
            "--tune",
            "k2=1e-320:1e-320:1",
            "--runs",
            "2",
            "--iterations",
            "1",
            "--out",
            "t",
        ],
    );
    let e = stderr(&o);
    assert!(!e.contains("NaN"), "{e}");
    assert!(o.status.success(), "{e}");
}

#[test]
fn a_single_pulse_table_gets_the_double_bracket_hint() {
    let o = check(
        "[disturbance.pulse]\nchannel = \"balance\"\nstart = 1\nduration = 1\ntorque = 1\n",
        &[],
    );
    assert_one_line_error(&o, &["disturbance.pulse", "[[disturbance.pulse]]"]);
}

#[test]
fn nonsense_hardware_values_are_refused() {
    for (text, key) in [
        (
            "[hardware.servo]\nframe_period = 0\n",
            "hardware.servo.frame_period",
        ),
        (
            "[hardware.motor]\ncounts_per_revolution = 0.5\n",
            "hardware.motor.counts_per_revolution",
        ),
        (
            "[controller]\nkind = \"lqi\"\n[controller.lqi]\nstate_weights = [0, 0, 0, 0, 0]\n",
            "controller.lqi.state_weights",
        ),
    ] {
        let o = check(text, &[]);
        assert_one_line_error(&o, &[key]);
    }
}

/// A figure no part of its class has (a servo range past a half-turn each
/// way, a dead band as wide as the range, a 1 GV battery) is refused in one
/// line naming the key, the value and the range; every figure at the edge
/// of its range is accepted; docs/HARDWARE.md lists every range as the
/// messages write it.
#[test]
fn hardware_values_outside_their_physical_range_are_refused() {
    for (text, needles) in [
        (
            "[hardware.servo]\nrange = 10\n",
            &["hardware.servo.range", "(0, π] rad", "(got 10)"][..],
        ),
        (
            "[hardware.servo]\nrange = 0.5\ndeadband = 0.6\n",
            &[
                "hardware.servo.deadband",
                "deadband = 0.6 rad",
                "range = 0.5 rad",
            ][..],
        ),
        (
            "[hardware]\nbattery_voltage = 1e9\n",
            &["hardware.battery_voltage", "[1, 60] V", "(got 1000000000)"][..],
        ),
        (
            "[hardware.servo]\nframe_period = 0.2\n",
            &[
                "hardware.servo.frame_period",
                "[0.001, 0.05] s",
                "(got 0.2)",
            ][..],
        ),
        (
            "[hardware.motor]\ngear_ratio = 0.5\n",
            &["hardware.motor.gear_ratio", "[1, 10000]", "(got 0.5)"][..],
        ),
    ] {
        assert_one_line_error(&check(text, &[]), needles);
    }
    // Every key of the hardware tables (as `check` writes them out) has a range.
    let o = check("[hardware]\n", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let resolved: toml::Table = String::from_utf8_lossy(&o.stdout).parse().unwrap();
    let mut keys = Vec::new();
    for (name, value) in resolved["hardware"].as_table().unwrap() {
        match value.as_table() {
            Some(part) => keys.extend(part.keys().map(|k| format!("hardware.{name}.{k}"))),
            None => keys.push(format!("hardware.{name}")),
        }
    }
    assert_eq!(
        keys.len(),
        spherebot_core::hardware::LIMITS.len(),
        "{keys:?}"
    );
    for key in &keys {
        assert!(
            spherebot_core::hardware::Limits::of(key).is_some(),
            "{key} has no range"
        );
    }
    let hardware = std::fs::read_to_string(repo_file("docs/HARDWARE.md")).unwrap();
    let section = &hardware[hardware.find("## Scenario keys").unwrap()..];
    let section = &section[..section[3..].find("\n## ").unwrap()];
    for l in &spherebot_core::hardware::LIMITS {
        let (table, key) = l.key.rsplit_once('.').unwrap();
        let row = section
            .lines()
            .find(|r| r.starts_with(&format!("| `{table}` | `{key}` |")))
            .unwrap_or_else(|| panic!("{} not listed in docs/HARDWARE.md", l.key));
        assert!(row.contains(&format!("| {l} |")), "{row}: not {l}");
        // Both edges of a range are inside it (the lower one when allowed).
        for x in [l.low, l.high] {
            if x == l.low && !l.low_allowed {
                continue;
            }
            let mut text = format!("[{table}]\n{key} = {x:?}\n");
            if l.key == "hardware.servo.deadband" {
                text = format!("[hardware.servo]\ndeadband = {x:?}\nrange = 3.141592653589793\n");
                if x == l.high {
                    continue;
                }
            }
            if l.key == "hardware.motor.no_load_current" && x == l.high {
                continue;
            }
            let o = check(&text, &[]);
            if !o.status.success() {
                // The cross-checks of the motor's figures may refuse an edge
                // the default others disagree with, naming the cross-check.
                let e = stderr(&o);
                assert!(
                    e.contains("disagree") || e.contains("must be below the stall current"),
                    "{text}: {e}"
                );
            }
        }
    }
}

/// The paper's scenarios are built in: `reproduce` works from any folder.
#[test]
fn reproduce_runs_outside_the_repository_root() {
    let dir = temp_dir("careful-reproduce-anywhere");
    let o = spherebot_in(&dir, &["reproduce", "--duration", "0.2", "--out", "r"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("r/summary.md").exists());
    assert!(dir.join("r/section-5/summary.md").exists());
}

/// The sweep documentation's example key indexes the default Ξy schedule
/// even when the file does not write it out.
#[test]
fn the_docs_example_key_sweeps_a_default_schedule() {
    let dir = temp_dir("careful-docs-example");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.05\n[sweep]\n\"disturbance.rolling_friction.2.1\" = { uniform = [1.0, 2.0] }\n",
    )
    .unwrap();
    let o = spherebot_in(
        &dir,
        &["sweep", "--scenario", "s.toml", "--runs", "2", "--out", "o"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("o/runs.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("disturbance.rolling_friction.2.1"));
}

#[test]
fn sweep_scatter_metric_is_the_users_choice() {
    let dir = temp_dir("careful-scatter");
    std::fs::write(
        dir.join("s.toml"),
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    )
    .unwrap();
    let o = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "s.toml",
            "--runs",
            "3",
            "--scatter",
            "max_abs_tau_x",
            "--out",
            "o",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.join("o/figures/scatter_robot.shell_mass.svg")).unwrap();
    assert!(svg.contains("max_abs_tau_x"), "the chosen metric is drawn");
    assert!(svg.contains("robot.shell_mass (kg)"), "the key's unit");
    let bad = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "s.toml",
            "--runs",
            "3",
            "--scatter",
            "nope",
            "--out",
            "b",
        ],
    );
    assert_one_line_error(&bad, &["--scatter nope"]);
}

/// Runs `spherebot` in `dir` with the words of `line`.
fn run_line(dir: &std::path::Path, line: &str) -> Output {
    spherebot_in(dir, &line.split_whitespace().collect::<Vec<_>>())
}

/// An LQI whose Riccati equation cannot be solved used to pass `check` and
/// then stop `simulate` with `controller configuration: \`controller.lqi\`
/// is out of range`: no line, no weights, no reason. It is refused before
/// any run, by every command, naming the key written and the values.
#[test]
fn an_lqi_that_cannot_be_designed_is_refused_naming_its_weights() {
    let o = check(
        "[controller]\nkind = \"lqi\"\n[controller.lqi]\ntorque_weight = 1e-300\n",
        &[],
    );
    assert_one_line_error(
        &o,
        &[
            "s.toml:4: controller.lqi.torque_weight:",
            "Riccati equation does not converge",
            "state_weights = [25, 4, 25, 1, 25], torque_weight = 1e-300",
        ],
    );
    assert!(!stderr(&o).contains("out of range"), "{}", stderr(&o));
    // The controller chosen on the command line is checked too.
    let dir = dir_with(
        "careful-lqi",
        "w.toml",
        "name = \"w\"\nduration = 0.05\n[controller.lqi]\nstate_weights = [1e300, 1, 1, 1, 1]\n",
    );
    let o = run_line(&dir, "simulate --scenario w.toml --controller lqi --out o");
    assert_one_line_error(
        &o,
        &["--controller lqi", "state_weights = [1e300, 1, 1, 1, 1]"],
    );
    assert!(!dir.join("o/metrics.json").exists());
    // reproduce runs an LQI on every base scenario: refused before its runs.
    let o = run_line(&dir, "reproduce --scenario w.toml --duration 0.05 --out r");
    assert_one_line_error(&o, &["w.toml: the LQI runs", "state_weights"]);
    assert!(!dir.join("r/summary.md").exists());
}

/// `reproduce --scenario` said nothing of keys that change none of its
/// runs (it replaces [controller], but [estimation] without `enabled` and
/// the 3D plant's keys on the decoupled plant are the user's).
#[test]
fn reproduce_names_the_keys_of_its_scenario_that_have_no_effect() {
    let dir = dir_with(
        "careful-reproduce-notes",
        "r.toml",
        "name = \"r\"\n[estimation]\ngyro_noise = 0.01\n[robot.inertia]\nyoke_mass = 0.1\n",
    );
    let o = run_line(&dir, "reproduce --scenario r.toml --duration 0.05 --out r");
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o).join("\n");
    assert!(
        n.contains("note: r.toml: estimation.gyro_noise has no effect")
            && n.contains("note: r.toml: robot.inertia.yoke_mass has no effect"),
        "{n}"
    );
    // On the 3D plant the inertia acts: no note for it.
    let o = run_line(
        &dir,
        "reproduce --scenario r.toml --plant 3d --duration 0.05 --out r3",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o).join("\n");
    assert!(!n.contains("yoke_mass"), "{n}");
}

/// `sweep --gains robust --controller nnsmc` named `controller.gains`, a
/// key the file does not have, as what has no effect: the note names the
/// option, as `simulate` and `check` do.
#[test]
fn a_sweep_names_the_gains_option_not_a_key_the_file_lacks() {
    let dir = dir_with(
        "careful-sweep-gains-note",
        "s.toml",
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    );
    let o = run_line(
        &dir,
        "sweep --scenario s.toml --runs 2 --controller nnsmc --gains robust --out o",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let n = notes(&o);
    assert!(
        n.len() == 1 && n[0].starts_with("note: s.toml: --gains robust: NNSMC reads only part"),
        "{n:?}"
    );
}

/// `tune` read its scenario again at the end to write tuned.toml: a file
/// edited during a long search gave a tuned.toml of the edited file (and a
/// scenario from a pipe hung there). The text that was tuned is the one
/// written out.
#[cfg(unix)]
#[test]
fn tune_reads_its_scenario_once() {
    let dir = temp_dir("careful-tune-once");
    let text = "name = \"once\"\nduration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n";
    let o = from_a_pipe(
        &dir,
        "tune --scenario pipe.toml --tune k2=1:1:10 --runs 2 --iterations 1 --out t",
        text,
        "tune waited for a second read of its scenario",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let tuned = std::fs::read_to_string(dir.join("t/tuned.toml")).unwrap();
    assert!(
        tuned.contains("name = \"once\"") && tuned.contains("k2 = "),
        "{tuned}"
    );
}

/// Runs the words of `line` in `dir` with `pipe.toml` a named pipe that
/// gives `text` once; the command must end within 120 s (else it is killed
/// and the test fails with `why`: it waited for a second read).
#[cfg(unix)]
fn from_a_pipe(dir: &std::path::Path, line: &str, text: &str, why: &str) -> Output {
    use std::os::unix::ffi::OsStrExt;
    let fifo = dir.join("pipe.toml");
    let c = std::ffi::CString::new(fifo.as_os_str().as_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let mut child = common::binary()
        .args(line.split_whitespace())
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Opening for writing waits for the reader; one write, then EOF.
    std::fs::OpenOptions::new()
        .write(true)
        .open(&fifo)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let begin = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if begin.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{why}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// `simulate`'s summary line gave a diverged run's last time as
/// `0.044000000000000004 s`: it is the last row's CSV time stamp.
#[test]
fn the_summary_line_gives_the_last_time_as_the_csv_does() {
    let dir = dir_with(
        "careful-last-time",
        "thrown.toml",
        "duration = 1.0\noutput_period = 1e-4\n[controller]\nkind = \"none\"\n[initial]\nx3 = 0.3\nx4 = 40.0\n",
    );
    let o = run_line(&dir, "simulate --scenario thrown.toml --out o");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("o/trajectory.csv")).unwrap();
    let last_t = csv.lines().last().unwrap().split(',').next().unwrap();
    assert_eq!(last_t, "0.044");
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains("441 rows, t = 0 to 0.044 s,"), "{summary}");
}

/// The sweep's and the tuning's messages printed 1e300 in 301 digits
/// (`uniform = [3000…000, …]`, `got 1 in [1000…000, …]`).
#[test]
fn sweep_and_tune_messages_print_no_300_digits() {
    for (distribution, got) in [
        ("uniform = [3e300, 1e300]", "(got uniform = [3e300, 1e300])"),
        (
            "normal = [1e300, 1e300]",
            "the scenario rejects the value -5e300",
        ),
        // A float written for an integer stays a float in the message.
        (
            "integer = [2.0, 3.0]",
            "two integers (got integer = [2.0, 3.0])",
        ),
    ] {
        let dir = dir_with(
            "careful-sweep-digits",
            "s.toml",
            &format!("duration = 0.05\n[sweep]\n\"robot.shell_mass\" = {{ {distribution} }}\n"),
        );
        let o = run_line(&dir, "sweep --scenario s.toml --runs 2 --out o");
        assert_one_line_error(&o, &[got]);
        assert!(stderr(&o).len() < 300, "{}", stderr(&o));
    }
    let dir = dir_with(
        "careful-tune-digits",
        "s.toml",
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    );
    let o = run_line(
        &dir,
        "tune --scenario s.toml --tune k2=1:1e308:1e308 --runs 2 --out t",
    );
    assert_one_line_error(
        &o,
        &["--tune k2=1:1e308:1e308:", "(got 1 in [1e308, 1e308])"],
    );
}

/// `tune --tune` bounds errors were prefixed `tune.k2`, a key no file has:
/// they name the option as written.
#[test]
fn tune_errors_name_the_option_as_written_not_a_tune_key() {
    let dir = dir_with(
        "careful-tune-option",
        "s.toml",
        "duration = 0.05\n[sweep]\n\"robot.shell_mass\" = { uniform = [2.4, 3.6] }\n",
    );
    for (tuned, needles) in [
        (
            "--tune k2=5:0:10",
            &[
                "--tune k2=5:0:10: needs 0 < lower <= start <= upper",
                "(got 5 in [0, 10])",
            ][..],
        ),
        (
            "--tune k1=1:0.5:2 --tune k2=3:1:2",
            &["--tune k2=3:1:2: needs", "(got 3 in [1, 2])"][..],
        ),
        (
            "--tune k2=1:0.5:2 --tune k2=1:0.5:3",
            &["--tune k2=1:0.5:3: k2 is tuned twice"][..],
        ),
    ] {
        let o = run_line(
            &dir,
            &format!("tune --scenario s.toml {tuned} --runs 2 --out t"),
        );
        assert_one_line_error(&o, needles);
        assert!(!stderr(&o).contains("tune.k"), "{}", stderr(&o));
        assert!(!dir.join("t").exists());
    }
}

/// `min-rate` and `reproduce` gave the step in full (`0.000…0001`, 300
/// digits for a step of 1e-300), and `min-rate` its upper bound only in steps.
#[test]
fn min_rate_and_reproduce_give_their_ranges_short() {
    let dir = dir_with(
        "careful-ranges",
        "tiny.toml",
        "name = \"tiny\"\nduration = 1e-296\nstep = 1e-300\ncontrol_period = 1e-300\noutput_period = 1e-300\n",
    );
    let o = run_line(&dir, "min-rate --scenario tiny.toml --max-period 1");
    assert_one_line_error(
        &o,
        &["between the step 1e-300 s and 10^7 steps, 1e-293 s (got 1)"],
    );
    let o = run_line(
        &dir,
        "reproduce --scenario tiny.toml --duration 1e-310 --out r",
    );
    assert_one_line_error(&o, &["at least the step 1e-300 s (got 1e-310)"]);
}
