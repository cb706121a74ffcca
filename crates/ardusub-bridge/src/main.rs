//! `ardusub-bridge`: the project's controller on a BlueROV2 through ArduSub, over MAVLink/UDP.
mod io;

use ardusub_link::bridge::{Bridge, Mission, Output, Settings};
use ardusub_link::log;
use ardusub_link::session::{MAX_SECONDS, Next, Session, SessionSettings};
use ardusub_link::thrusters::{FIRST_CHANNEL_DEFAULT, ThrusterMap};
use ardusub_link::watchdog::Fault;
use clap::{Parser, Subcommand, ValueEnum};
use io::{Link, Read};
use sg_adaptive::{Controller, ControllerConfig};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use thruster_allocation::AllocatorKind;
use vehicle_kinematics::Matrix6;

/// Flies the project's digital adaptive controller on a BlueROV2 (Heavy) through ArduSub, from a
/// companion computer, by RC override in MANUAL mode: the wrench mode (τ → ArduSub's six pilot
/// inputs, so that its own mixer produces τ) or the thruster mode (τ → the project's allocator →
/// each T200's pulse at the battery voltage → override channels 9–16 → the vehicle-side guard
/// script dsa_guard.lua, which drives the motors only while the commands keep coming).
///
/// Before it starts it reads the vehicle's safety parameters (FS_PILOT_INPUT, FS_PILOT_TIMEOUT,
/// RC_OVERRIDE_TIME, SYSID_MYGCS, the channel map or the motor outputs) and sees ArduSub's motors
/// at rest with neutral inputs; it never arms the vehicle unless given --arm; it commands only
/// while the vehicle is armed in MANUAL, its telemetry is fresh and the vehicle echoes what it
/// sends. Every way out — the mission's end, SIGINT/SIGTERM, a failsafe, an I/O error, a panic —
/// sends neutral for two periods, then releases the channels. Exit status: 0 the mission ended
/// (its duration, or a signal); 1 a failsafe ended it, the vehicle was refused, or the mission
/// did not start within --wait; 2 a bad argument or file, or a socket that cannot be opened.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Re-runs the controller on a log (--log of an earlier run) and checks that its τ is the
    /// logged one bit for bit. Give the same --scenario/--controller/--mass/--delay as the run.
    Replay {
        /// The log (CSV).
        log: PathBuf,
        #[command(flatten)]
        controller: ControllerArgs,
    },
}

#[derive(clap::Args, Debug)]
struct ControllerArgs {
    /// A scenario (RON): its controller, its controller's M and its path (flown relative to the
    /// pose where the mission starts). Without it: station keeping with --controller and --mass.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// The controller preset without --scenario: robust (the default to fly) or paper.
    #[arg(long, default_value = "robust")]
    controller: String,
    /// The vehicle preset whose M the controller is given without --scenario (nothing else of it).
    #[arg(long, default_value = "bluerov2_heavy_wu2018")]
    mass: String,
    /// The loop delay to declare (s): the controller predicts over it (default: the preset's).
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    delay: Option<f64>,
}

/// How τ reaches the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum OutputMode {
    /// τ → the six pilot inputs (channels 1–6), ArduSub's mixer drives the motors.
    Wrench,
    /// τ → the allocator → eight T200 pulses on channels 9–16, which the vehicle-side guard
    /// (dsa_guard.lua) writes to the motors while they keep coming.
    Thrusters,
}

/// The estimator between the readings and the controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum EstimatorArg {
    /// None: the readings, brought to the tick along their velocities.
    None,
    /// A constant-velocity Kalman filter per DOF.
    Kinematic,
    /// The same, predicting with the controller's own model (M and U).
    Model,
    /// The unknown acceleration as a third state per DOF, the applied force's M⁻¹τ as an input.
    ForceInput,
}

/// The thruster mode's allocator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum AllocatorArg {
    /// The exact best attainable wrench inside the thrusters' limits.
    BoxLs,
    /// ArduSub's own: pseudo-inverse, each group scaled down as a whole.
    GroupScaling,
    /// Pseudo-inverse, each thruster clipped.
    PseudoInverse,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// The MAVLink link: `udpin:ADDR:PORT` (listen; reply to the vehicle's address: what
    /// BlueOS's router sends to), `udpout:ADDR:PORT` (send first), `tcpout:ADDR:PORT` (connect
    /// to a TCP server: ArduPilot SITL's 5760, MAVProxy, BlueOS), `tcpin:ADDR:PORT` (serve one
    /// TCP client: a router's TCP client endpoint; it must connect within --wait) or
    /// `serial:DEVICE:BAUD` (the autopilot's USB port or a radio: `serial:/dev/ttyACM0:115200`).
    #[arg(long, default_value = "udpin:0.0.0.0:14550")]
    connect: String,
    #[command(flatten)]
    controller: ControllerArgs,
    /// Stop after this long (s, from the mission's start); default: the scenario path's length,
    /// station keeping until a signal.
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    duration: Option<f64>,
    /// How τ reaches the vehicle.
    #[arg(long, value_enum, default_value_t = OutputMode::Wrench)]
    output: OutputMode,
    /// The thruster mode's allocator.
    #[arg(long, value_enum, default_value_t = AllocatorArg::BoxLs)]
    allocator: AllocatorArg,
    /// The thruster mode: the override channel of MOT_1 (MOT_i on this + i − 1; 9, 10 or 11).
    #[arg(long, default_value_t = FIRST_CHANNEL_DEFAULT)]
    first_channel: usize,
    /// The thruster mode: the motors whose MOT_n_DIRECTION is −1 (e.g. `--reversed 1,3,6`);
    /// each is sent the pulse of the opposite thrust (the guard writes pulses raw).
    #[arg(long, value_delimiter = ',', value_name = "N,...")]
    reversed: Vec<usize>,
    /// The battery voltage (V, 10–20) of the thrusters' limits and curve until the vehicle
    /// reports one (SYS_STATUS, fresh, within 10–20 V), and always with --fixed-volts.
    #[arg(
        long,
        default_value_t = 14.8,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    volts: f64,
    /// Use --volts only, not the battery voltage the vehicle reports.
    #[arg(long)]
    fixed_volts: bool,
    /// Take the body velocity from a DVL's VISION_POSITION_DELTA when one is fresh (≤ 0.3 s),
    /// not from the EKF (which already fuses the DVL, and filters its noise).
    #[arg(long)]
    dvl_velocity: bool,
    /// An estimator between the readings and the controller (sensor σ: position 0.05 m, depth
    /// 0.01 m, roll/pitch 0.5°, heading 1°, velocity 1 cm/s, rates 0.5°/s; σ_a 1 per DOF).
    #[arg(long, value_enum, default_value_t = EstimatorArg::None)]
    estimator: EstimatorArg,
    /// Compute and log everything, send nothing to the vehicle.
    #[arg(long)]
    dry_run: bool,
    /// Arm the vehicle and switch it to MANUAL (otherwise the pilot must).
    #[arg(long)]
    arm: bool,
    /// Write one CSV row per control period here.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// The system id to send with: the vehicle's SYSID_MYGCS (ArduSub takes RC overrides only
    /// from its ground station's id). Disable the topside's joystick while the bridge flies.
    #[arg(long, default_value_t = 255)]
    gcs_system_id: u8,
    /// Give up (status 1) if the mission has not started within this long (s): no vehicle
    /// heard, not armed in MANUAL, no usable state.
    #[arg(
        long,
        default_value_t = 30.0,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    wait: f64,
}

/// An error that ends the program with status 2.
#[derive(Debug)]
pub(crate) struct Fatal(pub(crate) String);

impl<E: std::fmt::Display> From<E> for Fatal {
    fn from(e: E) -> Self {
        Self(e.to_string())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.command {
        Some(Command::Replay { log, controller }) => replay(&log, &controller),
        None => run(&args.run),
    };
    match result {
        Ok(code) => code,
        Err(Fatal(e)) => {
            eprintln!("ardusub-bridge: {e}");
            ExitCode::from(2)
        }
    }
}

/// The controller, its mission and the path's length.
fn controller_and_mission(a: &ControllerArgs) -> Result<(Controller, Mission, Option<f64>), Fatal> {
    let (mut config, mass, mission, length): (ControllerConfig, Matrix6, Mission, Option<f64>) =
        match &a.scenario {
            Some(path) => {
                let s = closed_loop::scenario::Scenario::from_file(path)?;
                heavy_frame(s.vehicle()).map_err(|why| {
                    Fatal(format!(
                        "--scenario {}: its vehicle {why}; the bridge's two modes know the BlueROV2 Heavy's vectored frame only (ArduSub's SUB_FRAME_VECTORED_6DOF, the project's MOT_1…8 poses)",
                        path.display()
                    ))
                })?;
                let reference = s.reference().clone();
                let length = reference.duration();
                (
                    s.spec().controller.clone(),
                    *s.controller_mass(),
                    Mission::Path(Box::new(move |t| reference.at(t))),
                    Some(length),
                )
            }
            None => {
                let config = ControllerConfig::preset(&a.controller).ok_or_else(|| {
                    Fatal(format!(
                        "--controller {:?}: the presets are robust, paper",
                        a.controller
                    ))
                })?;
                let vehicle =
                    vehicle_dynamics::presets::Preset::from_name(&a.mass)?.try_vehicle()?;
                let mass = *vehicle_dynamics::VehicleModel::mass_matrix(&vehicle);
                (config, mass, Mission::Hold, None)
            }
        };
    if let Some(d) = a.delay {
        config.delay = d;
    }
    let controller = Controller::new(&config, &mass).map_err(|e| match a.delay {
        Some(d) => Fatal(format!("--delay {d}: {e}")),
        None => Fatal(format!("the controller: {e}")),
    })?;
    Ok((controller, mission, length))
}

/// Whether `vehicle` flies on the BlueROV2 Heavy's thrusters (the only frame the wrench mode's
/// mixer and the thruster mode's allocation know): its thrusters at the Heavy's poses (1 mm,
/// 1e-3 in direction), or, for a vehicle file without thrusters, a BlueROV2 Heavy by name.
fn heavy_frame(vehicle: &vehicle_dynamics::Vehicle) -> Result<(), String> {
    let name = vehicle.name();
    let Some(layout) = vehicle.thrusters() else {
        let lower = name.to_lowercase();
        return if lower.contains("bluerov2 heavy") || lower.contains("bluerov2_heavy") {
            Ok(())
        } else {
            Err(format!(
                "`{name}` has no thrusters and is not a BlueROV2 Heavy"
            ))
        };
    };
    let heavy =
        thruster_allocation::bluerov2_heavy(thruster_allocation::ThrustModel::T200 { volts: 16.0 });
    let unit = |d: [f64; 3]| {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|x| x / n)
    };
    let same = layout.specs().len() == heavy.len()
        && layout.specs().iter().zip(&heavy).all(|(a, b)| {
            let (da, db) = (unit(a.direction), unit(b.direction));
            (0..3).all(|i| {
                (a.position[i] - b.position[i]).abs() <= 1e-3 && (da[i] - db[i]).abs() <= 1e-3
            })
        });
    if same {
        Ok(())
    } else {
        Err(format!(
            "`{name}` has {} thrusters that are not the BlueROV2 Heavy's",
            layout.specs().len()
        ))
    }
}

fn replay(path: &Path, a: &ControllerArgs) -> Result<ExitCode, Fatal> {
    let text =
        std::fs::read_to_string(path).map_err(|e| Fatal(format!("{}: {e}", path.display())))?;
    let (controller, _, _) = controller_and_mission(a)?;
    let r =
        log::replay(&text, controller).map_err(|e| Fatal(format!("{}: {e}", path.display())))?;
    println!(
        "{}: {} controller steps, {} with the logged τ bit for bit",
        path.display(),
        r.steps,
        r.identical
    );
    if r.steps == 0 {
        println!(
            "{}: no controller step to compare (the bridge never had a state with the vehicle armed in MANUAL)",
            path.display()
        );
        return Ok(ExitCode::from(1));
    }
    if let Some((line, logged, replayed)) = r.first_difference {
        println!("first difference at line {line}: logged {logged:?}, replayed {replayed:?}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The estimator of --estimator: a typical ROV sensor suite (position from
/// ArduSub's EKF taken at 5 cm), σ_a 1 per DOF (the field scenario's).
fn estimator_of(kind: EstimatorArg) -> Option<state_estimation::EstimatorConfig> {
    use state_estimation::EstimatorKind;
    let kind = match kind {
        EstimatorArg::None => return None,
        EstimatorArg::Kinematic => EstimatorKind::Kinematic,
        EstimatorArg::Model => EstimatorKind::Model,
        EstimatorArg::ForceInput => EstimatorKind::ForceInput,
    };
    let (deg, cm) = (std::f64::consts::PI / 180.0, 0.01);
    Some(state_estimation::EstimatorConfig {
        kind,
        measurement_sigma: [
            5.0 * cm,
            5.0 * cm,
            cm,
            0.5 * deg,
            0.5 * deg,
            deg,
            cm,
            cm,
            cm,
            0.5 * deg,
            0.5 * deg,
            0.5 * deg,
        ],
        acceleration_sigma: [1.0; 6],
        delayed: false,
        bias_walk: None,
    })
}

/// The output of --output, --allocator, --first-channel, --reversed, --volts.
fn output_of(a: &RunArgs) -> Result<Output, Fatal> {
    if a.output == OutputMode::Wrench {
        if !a.reversed.is_empty() {
            return Err(Fatal(
                "--reversed: only for --output thrusters (in the wrench mode ArduSub's \
                 MOT_n_DIRECTION applies)"
                    .into(),
            ));
        }
        return Output::wrench_bluerov2_heavy(a.volts).map_err(|e| Fatal(format!("--volts: {e}")));
    }
    let mut reversed = [false; 8];
    for &n in &a.reversed {
        if !(1..=8).contains(&n) {
            return Err(Fatal(format!("--reversed {n}: motors are 1–8")));
        }
        if reversed[n - 1] {
            return Err(Fatal(format!("--reversed: motor {n} given twice")));
        }
        reversed[n - 1] = true;
    }
    let allocator = match a.allocator {
        AllocatorArg::BoxLs => AllocatorKind::BoxLeastSquares,
        AllocatorArg::GroupScaling => AllocatorKind::GroupScaling,
        AllocatorArg::PseudoInverse => AllocatorKind::PseudoInverseClamp,
    };
    if a.first_channel != FIRST_CHANNEL_DEFAULT {
        return Err(Fatal(format!(
            "--first-channel {}: must be {FIRST_CHANNEL_DEFAULT} (the guard reads MOT_1…8 from override channels 9–16; ArduPilot's RC_Channels::set_override drops channels 17–18)",
            a.first_channel
        )));
    }
    ThrusterMap::bluerov2_heavy(a.volts, allocator, a.first_channel, reversed)
        .map(Output::from)
        .map_err(|e| Fatal(format!("--volts: {e}")))
}

/// A number of seconds from a flag: finite, > 0 and at most a day.
fn seconds(flag: &str, v: f64) -> Result<f64, Fatal> {
    if v.is_finite() && v > 0.0 && v <= MAX_SECONDS {
        Ok(v)
    } else {
        Err(Fatal(format!(
            "{flag} {v}: must be finite, > 0 and at most {MAX_SECONDS} s"
        )))
    }
}

/// The session of the arguments: the controller, the output, the bridge and its policies.
fn session_of(a: &RunArgs) -> Result<Session, Fatal> {
    let (controller, mission, length) = controller_and_mission(&a.controller)?;
    let duration = match a.duration.or(length) {
        Some(d) => Some(seconds("--duration", d)?),
        None => None,
    };
    let wait = seconds("--wait", a.wait)?;
    if a.gcs_system_id == 0 {
        return Err(Fatal(
            "--gcs-system-id 0: MAVLink's system ids are 1–255 (0 is the broadcast id)".into(),
        ));
    }
    let output = output_of(a)?;
    let settings = Settings {
        dry_run: a.dry_run,
        gcs_system_id: a.gcs_system_id,
        battery_volts: !a.fixed_volts,
        dvl_velocity: a.dvl_velocity,
        ..Settings::default()
    };
    let mut bridge =
        Bridge::new(settings, controller, output, mission).map_err(|e| Fatal(e.to_string()))?;
    if let Some(config) = estimator_of(a.estimator) {
        bridge = bridge
            .with_estimator(&config)
            .map_err(|e| Fatal(e.to_string()))?;
    }
    let session = SessionSettings {
        wait,
        duration,
        arm: a.arm && !a.dry_run,
        preflight: !a.dry_run,
        ..SessionSettings::default()
    };
    Session::new(bridge, session).map_err(|e| Fatal(e.to_string()))
}

fn open_log(path: Option<&Path>) -> Result<Option<std::io::BufWriter<std::fs::File>>, Fatal> {
    let Some(p) = path else {
        return Ok(None);
    };
    let file = std::fs::File::create(p).map_err(|e| Fatal(format!("{}: {e}", p.display())))?;
    let mut f = std::io::BufWriter::new(file);
    writeln!(f, "{}", log::header()).map_err(|e| Fatal(format!("{}: {e}", p.display())))?;
    Ok(Some(f))
}

/// SIGINT and SIGTERM set the flag (the loop hands them to the session).
fn signals() -> Result<Arc<AtomicBool>, Fatal> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|e| Fatal(e.to_string()))?;
    }
    Ok(stop)
}

/// Bytes in until `deadline` (s on `now`'s clock); an error is handed to the session.
fn receive_until(
    link: &mut Link,
    session: &mut Session,
    buf: &mut [u8],
    deadline: f64,
    now: &impl Fn() -> f64,
) {
    while let Some(left) = Some(deadline - now()).filter(|l| *l > 0.0) {
        match link.read(buf, Duration::from_secs_f64(left.max(1e-4))) {
            Ok(Read::Nothing) => {}
            Ok(Read::Bytes(n, source)) => session.receive(&buf[..n], source, now()),
            Err(kind) => {
                let receiving = true;
                return session.fail(Fault::Io { kind, receiving });
            }
        }
    }
}

/// The frames out to the vehicle; an error is handed to the session (the stop goes on).
fn send_all(link: &mut Link, session: &mut Session, frames: &[Vec<u8>]) {
    let to = session.reply_to();
    for frame in frames {
        if let Err(kind) = link.send(to, frame) {
            let receiving = false;
            session.fail(Fault::Io { kind, receiving });
        }
    }
}

/// How the run ended, and the decoders' counts, on stderr.
fn report(session: &Session, message: &str) {
    let c = session.bridge().counters();
    eprintln!("ardusub-bridge: {message}");
    if let Some(firmware) = session.bridge().telemetry().firmware {
        eprintln!("ardusub-bridge: the vehicle's firmware: {firmware}");
    }
    eprintln!(
        "ardusub-bridge: {} datagrams (or stream reads), {} messages, {} ignored datagrams, {} undecodable frames, {} foreign messages",
        c.datagrams,
        c.messages,
        c.ignored_datagrams,
        c.undecodable,
        session.bridge().telemetry().foreign
    );
}

/// The program's loop: bytes in until the period's deadline, one session period, its frames out.
/// Every way out goes through the session's stop sequence; a panic anywhere in an iteration (the
/// decoder, the law, the output) sends the session's emergency frames at once.
fn run(a: &RunArgs) -> Result<ExitCode, Fatal> {
    let mut session = session_of(a)?;
    let h = session.bridge().controller().period();
    let mut link = Link::open(&a.connect, Duration::from_secs_f64(a.wait))?;
    let mut log = open_log(a.log.as_deref())?;
    let stop = signals()?;
    let clock = Instant::now();
    let now = || clock.elapsed().as_secs_f64();
    let (mut next_tick, mut buf) = (h, vec![0u8; 65_536]);
    loop {
        let iteration = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            receive_until(&mut link, &mut session, &mut buf, next_tick, &now);
            if stop.load(Ordering::Relaxed) {
                session.fail(Fault::Signal);
            }
            let period = session.period(now());
            send_all(&mut link, &mut session, &period.send);
            period
        }));
        let Ok(period) = iteration else {
            // The session's state is not to be trusted: neutral and the release at once.
            let frames = session.emergency();
            send_all(&mut link, &mut session, &frames);
            report(&session, &format!("neutral: {}", Fault::Panic));
            return Ok(ExitCode::from(1));
        };
        next_tick += h;
        if let Some(f) = log.as_mut() {
            // A log that cannot be written is not a reason to leave thrusters running.
            let _ = writeln!(f, "{}", log::row(&period.record));
        }
        if let Next::Exit(exit) = period.next {
            let _ = log.as_mut().map(std::io::Write::flush);
            report(&session, &exit.message);
            return Ok(ExitCode::from(exit.status));
        }
    }
}
