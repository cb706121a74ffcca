//! The README documents every flag the binary's `--help` prints (a flag added without its row
//! fails here), and the binary refuses bad arguments with status 2 and a message.

use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_ardusub-bridge");

fn help(args: &[&str]) -> String {
    let out = Command::new(EXE)
        .args(args)
        .arg("--help")
        .output()
        .expect("runs");
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn flags(text: &str) -> Vec<String> {
    let mut v: Vec<String> = text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .filter(|w| w.starts_with("--") && w.len() > 2)
        .map(str::to_string)
        .collect();
    v.sort();
    v.dedup();
    v
}

#[test]
fn every_flag_of_the_help_is_in_the_readme() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).expect("README");
    let mut all = flags(&help(&[]));
    all.extend(flags(&help(&["replay"])));
    assert!(all.len() >= 12, "{all:?}");
    for f in all {
        assert!(
            readme.contains(&format!("`{f}")),
            "the README does not document {f}"
        );
    }
}

#[test]
fn bad_arguments_are_refused_with_status_2() {
    for args in [
        vec!["--connect", "tcp:1.2.3.4:5"],
        vec!["--volts", "25", "--connect", "udpout:127.0.0.1:9"],
        vec!["--volts", "nan", "--connect", "udpout:127.0.0.1:9"],
        vec!["--controller", "fast"],
        vec!["--mass", "submarine"],
        vec!["--duration", "-1", "--connect", "udpout:127.0.0.1:9"],
        vec!["--delay", "-0.1", "--connect", "udpout:127.0.0.1:9"],
        vec!["--scenario", "/nonexistent.ron"],
        vec!["replay", "/nonexistent.csv"],
        vec![
            "--output",
            "thrusters",
            "--first-channel",
            "8",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        vec![
            "--output",
            "thrusters",
            "--first-channel",
            "12",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        vec![
            "--output",
            "thrusters",
            "--reversed",
            "9",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        vec![
            "--output",
            "thrusters",
            "--reversed",
            "0",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        vec![
            "--output",
            "thrusters",
            "--volts",
            "9",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        vec!["--reversed", "1", "--connect", "udpout:127.0.0.1:9"],
    ] {
        let out = Command::new(EXE).args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("ardusub-bridge:"), "{args:?}: {err}");
    }
}

#[test]
fn an_unknown_mode_or_allocator_is_refused_with_the_values_there_are() {
    for (args, values) in [
        (["--output", "rpm"], "wrench, thrusters"),
        (
            ["--allocator", "magic"],
            "box-ls, group-scaling, pseudo-inverse",
        ),
    ] {
        let out = Command::new(EXE).args(args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("invalid value") && err.contains(values),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_replay_of_a_file_that_is_not_a_log_names_the_line() {
    let dir = std::env::temp_dir().join(format!("ardusub-bridge-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "a,b,c\n").expect("write");
    let out = Command::new(EXE)
        .arg("replay")
        .arg(&bad)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("line 1") && err.contains("bad.csv"), "{err}");
}

#[test]
fn the_readme_names_every_column_of_the_log() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).expect("README");
    let columns = ardusub_link::log::columns();
    assert_eq!(columns.len(), ardusub_link::log::COLUMNS);
    for c in columns {
        assert!(
            readme.contains(&format!("`{c}`")),
            "the README's log table lacks {c}"
        );
    }
}

#[test]
fn nan_zero_and_out_of_range_values_and_an_unwritable_log_are_refused() {
    let dir = std::env::temp_dir().join(format!("ardusub-bridge-bad-{}", std::process::id()));
    let log = dir.join("missing-folder").join("run.csv");
    let log = log.to_string_lossy().into_owned();
    for (args, says) in [
        (vec!["--wait", "nan"], "--wait"),
        (vec!["--wait", "0"], "--wait"),
        (vec!["--duration", "nan"], "--duration"),
        (vec!["--duration", "0"], "--duration"),
        (vec!["--duration", "1e400"], "--duration"),
        (vec!["--volts", "0"], "--volts"),
        (vec!["--delay", "nan"], "delay"),
        (vec!["--gcs-system-id", "300"], "--gcs-system-id"),
        (vec!["--log", log.as_str()], "missing-folder"),
        // Issue 34's cases: a huge wait (was a panic), the broadcast id, a motor twice, a port
        // out of range and a host that does not resolve, channels 17–18.
        (vec!["--wait", "1e308"], "--wait"),
        (vec!["--wait", "inf"], "--wait"),
        (vec!["--duration", "1e12"], "--duration"),
        (vec!["--gcs-system-id", "0"], "--gcs-system-id"),
        (
            vec!["--output", "thrusters", "--reversed", "1,1"],
            "--reversed",
        ),
        (
            vec!["--output", "thrusters", "--first-channel", "10"],
            "--first-channel",
        ),
        (
            vec!["--output", "thrusters", "--first-channel", "11"],
            "--first-channel",
        ),
    ] {
        let out = Command::new(EXE)
            .args(["--connect", "udpout:127.0.0.1:9"])
            .args(&args)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    assert!(!dir.exists(), "nothing written");
}

#[test]
fn a_bad_connect_address_is_refused_naming_the_flag() {
    for connect in [
        "udpin:127.0.0.1:99999",
        "udpout:127.0.0.1:port",
        "udpin:no-such-host.invalid:14550",
        "tcpout:127.0.0.1",
        "serial:/dev/ttyACM0",
    ] {
        let out = Command::new(EXE)
            .args(["--connect", connect, "--wait", "1"])
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{connect}: {err}");
        assert!(err.contains("--connect"), "{connect}: {err}");
    }
}

#[test]
fn sigint_and_sigterm_while_waiting_in_recv_end_with_status_0_every_time() {
    // Issue 34: a signal during a blocking read returned EINTR, which ended the bridge with
    // status 2 and nothing sent; it is now "nothing received", and the stop sequence runs.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port();
    for (k, signal) in ["INT", "TERM", "INT", "TERM", "INT", "TERM"]
        .iter()
        .enumerate()
    {
        let child = Command::new(EXE)
            .args([
                "--connect",
                &format!("udpin:127.0.0.1:{}", port + k as u16 % 2),
            ])
            .args(["--wait", "20"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("starts");
        std::thread::sleep(std::time::Duration::from_millis(300 + 37 * k as u64));
        let sent = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(sent.success());
        let out = child.wait_with_output().expect("ends");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "SIG{signal}: {err}");
        assert!(err.contains("SIGINT or SIGTERM"), "SIG{signal}: {err}");
    }
}

#[test]
fn a_scenario_whose_vehicle_is_not_a_bluerov2_heavy_is_refused() {
    // Issue 34: the modes know the Heavy's frame only; another vehicle's scenario flew on it.
    let dir = std::env::temp_dir().join(format!("ardusub-bridge-rexrov-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/short_move.ron"
    ))
    .expect("the test scenario")
    .replace(
        "vehicle: Builtin(\"bluerov2_heavy_vonbenzon2022\")",
        "vehicle: Builtin(\"rexrov_berg2012\")",
    );
    assert!(text.contains("rexrov"));
    let file = dir.join("rexrov.ron");
    std::fs::write(&file, text).expect("write");
    for output in ["wrench", "thrusters"] {
        let out = Command::new(EXE)
            .args([
                "--connect",
                "udpout:127.0.0.1:9",
                "--output",
                output,
                "--scenario",
            ])
            .arg(&file)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{output}: {err}");
        assert!(
            err.contains("--scenario") && err.contains("RexROV"),
            "{output}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_numeric_flag_is_refused_at_nan_infinity_zero_negative_and_huge_naming_it() {
    // (flag, the values it refuses; --delay takes 0: no declared delay)
    for (flag, values) in [
        (
            "--duration",
            &["nan", "inf", "-inf", "0", "-1", "1e308"][..],
        ),
        ("--wait", &["nan", "inf", "-inf", "0", "-1", "1e308"][..]),
        ("--volts", &["nan", "inf", "-inf", "0", "-1", "1e308"][..]),
        ("--delay", &["nan", "inf", "-inf", "-1", "1e308"][..]),
        ("--gcs-system-id", &["0", "-1", "256"][..]),
        ("--first-channel", &["0", "-1", "8", "12"][..]),
    ] {
        for v in values {
            let out = Command::new(EXE)
                .args(["--connect", "udpout:127.0.0.1:9", "--output", "thrusters"])
                .arg(format!("{flag}={v}"))
                .output()
                .expect("runs");
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{flag} {v}: {err}");
            assert!(err.contains(flag), "{flag} {v}: {err}");
        }
    }
}

#[test]
fn a_replay_of_a_log_without_a_controller_step_is_a_failure_not_a_pass() {
    // Issue 35 item 8: "0 controller steps, 0 with the logged τ bit for bit" exited 0.
    let dir = std::env::temp_dir().join(format!("ardusub-bridge-empty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let log = dir.join("empty.csv");
    std::fs::write(&log, format!("{}\n", ardusub_link::log::header())).expect("write");
    let out = Command::new(EXE)
        .arg("replay")
        .arg(&log)
        .output()
        .expect("runs");
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("no controller step"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}
