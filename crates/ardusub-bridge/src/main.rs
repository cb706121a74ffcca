//! `ardusub-bridge`: the project's controller on a BlueROV2 through ArduSub, over MAVLink/UDP.
use ardusub_bridge::bridge::{Bridge, Mission, Output, Settings};
use ardusub_bridge::link::{self, MODE_MANUAL};
use ardusub_bridge::log;
use ardusub_bridge::thrusters::{FIRST_CHANNEL_DEFAULT, ThrusterMap};
use clap::{Parser, Subcommand, ValueEnum};
use mavlink::dialects::ardupilotmega::{COMMAND_LONG_DATA, MavCmd, MavMessage};
use sg_adaptive::{Controller, ControllerConfig};
use std::io::{Read as _, Write as _};
use std::net::{SocketAddr, TcpStream, UdpSocket};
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
/// each T200's pulse at the battery voltage → the RC channels ArduSub passes through to the
/// motors: SERVO1..8_FUNCTION = RCIN9..16).
///
/// It never arms the vehicle unless given --arm; it commands only while the vehicle is armed in
/// MANUAL and its telemetry (ATTITUDE with LOCAL_POSITION_NED, or ODOMETRY) is fresh; it goes
/// neutral (1500 µs on its channels, latched) on stale telemetry, a controller error, a reboot,
/// a mode change or SIGINT/SIGTERM, and releases the channels when it exits. Exit status: 0 when
/// the mission ended (its duration, or a signal); 1 when a failsafe ended it or the mission did not start within --wait; 2 on a bad argument
/// or file, or a socket that cannot be opened.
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
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    delay: Option<f64>,
}

/// How τ reaches the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum OutputMode {
    /// τ → the six pilot inputs (channels 1–6), ArduSub's mixer drives the motors.
    Wrench,
    /// τ → the allocator → eight T200 pulses on the passthrough channels (--first-channel).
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
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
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
    /// each is sent the pulse of the opposite thrust (passthrough skips ArduSub's direction).
    #[arg(long, value_delimiter = ',', value_name = "N,...")]
    reversed: Vec<usize>,
    /// The battery voltage (V, 10–20) of the thrusters' limits and curve until the vehicle
    /// reports one (SYS_STATUS, fresh, within 10–20 V), and always with --fixed-volts.
    #[arg(long, default_value_t = 14.8, allow_negative_numbers = true)]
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
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    wait: f64,
}

/// An error that ends the program with status 2.
#[derive(Debug)]
struct Fatal(String);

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
    Ok((Controller::new(&config, &mass)?, mission, length))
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
    if let Some((line, logged, replayed)) = r.first_difference {
        println!("first difference at line {line}: logged {logged:?}, replayed {replayed:?}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The estimator of --estimator: the typical sensor suite of `shared/vehicles.md` (position from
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
        reversed[n - 1] = true;
    }
    let allocator = match a.allocator {
        AllocatorArg::BoxLs => AllocatorKind::BoxLeastSquares,
        AllocatorArg::GroupScaling => AllocatorKind::GroupScaling,
        AllocatorArg::PseudoInverse => AllocatorKind::PseudoInverseClamp,
    };
    if !(9..=11).contains(&a.first_channel) {
        return Err(Fatal(format!(
            "--first-channel {}: must be 9, 10 or 11 (eight channels within the override's 9–18)",
            a.first_channel
        )));
    }
    ThrusterMap::bluerov2_heavy(a.volts, allocator, a.first_channel, reversed)
        .map(Output::from)
        .map_err(|e| Fatal(format!("--volts: {e}")))
}

/// The link to the vehicle.
enum Link {
    /// UDP: the socket, where to send (known at once for udpout, from the vehicle's first
    /// datagram for udpin) and whether to learn it.
    Udp {
        socket: UdpSocket,
        dest: Option<SocketAddr>,
        listen: bool,
    },
    /// A TCP connection (the vehicle, SITL, MAVProxy or BlueOS serving it).
    Tcp(TcpStream),
    /// A serial port (the autopilot's USB or a telemetry radio), 8N1, no flow control.
    Serial(serialport::TTYPort),
}

/// What one read gave.
enum Read {
    /// Nothing before the timeout.
    Nothing,
    /// A datagram (UDP) and its sender.
    Datagram(usize, SocketAddr),
    /// A chunk of the stream (TCP).
    Chunk(usize),
}

impl Link {
    fn open(connect: &str, wait: Duration) -> Result<Self, Fatal> {
        let parse = |s: &str| -> Result<SocketAddr, Fatal> {
            use std::net::ToSocketAddrs as _;
            s.to_socket_addrs()?
                .next()
                .ok_or_else(|| Fatal(format!("--connect {connect:?}: no address")))
        };
        if let Some(addr) = connect.strip_prefix("udpin:") {
            Ok(Self::Udp {
                socket: UdpSocket::bind(parse(addr)?)?,
                dest: None,
                listen: true,
            })
        } else if let Some(addr) = connect.strip_prefix("udpout:") {
            Ok(Self::Udp {
                socket: UdpSocket::bind("0.0.0.0:0")?,
                dest: Some(parse(addr)?),
                listen: false,
            })
        } else if let Some(addr) = connect.strip_prefix("tcpout:") {
            let to = parse(addr)?;
            let stream = TcpStream::connect_timeout(&to, Duration::from_secs(5))
                .map_err(|e| Fatal(format!("--connect {connect:?}: {e}")))?;
            stream.set_nodelay(true)?;
            Ok(Self::Tcp(stream))
        } else if let Some(addr) = connect.strip_prefix("tcpin:") {
            let listener = std::net::TcpListener::bind(parse(addr)?)
                .map_err(|e| Fatal(format!("--connect {connect:?}: {e}")))?;
            listener.set_nonblocking(true)?;
            let deadline = Instant::now() + wait;
            loop {
                match listener.accept() {
                    Ok((stream, _)) => {
                        stream.set_nonblocking(false)?;
                        stream.set_nodelay(true)?;
                        return Ok(Self::Tcp(stream));
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        if Instant::now() >= deadline {
                            return Err(Fatal(format!(
                                "--connect {connect:?}: no client connected within --wait"
                            )));
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                    Err(e) => return Err(Fatal(format!("--connect {connect:?}: {e}"))),
                }
            }
        } else if let Some(spec) = connect.strip_prefix("serial:") {
            let (path, baud) = spec
                .rsplit_once(':')
                .and_then(|(p, b)| Some((p, b.parse::<u32>().ok().filter(|&b| b > 0)?)))
                .ok_or_else(|| {
                    Fatal(format!(
                        "--connect {connect:?}: give serial:DEVICE:BAUD (e.g. serial:/dev/ttyACM0:115200)"
                    ))
                })?;
            let port = serialport::new(path, baud)
                .timeout(Duration::from_millis(10))
                .open_native()
                .map_err(|e| Fatal(format!("--connect {connect:?}: {e}")))?;
            Ok(Self::Serial(port))
        } else {
            Err(Fatal(format!(
                "--connect {connect:?}: give udpin:ADDR:PORT, udpout:ADDR:PORT, tcpout:ADDR:PORT, \
                 tcpin:ADDR:PORT or serial:DEVICE:BAUD"
            )))
        }
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<Read, Fatal> {
        let quiet = |e: &std::io::Error| {
            matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            )
        };
        match self {
            Self::Udp { socket, .. } => {
                socket.set_read_timeout(Some(timeout))?;
                match socket.recv_from(buf) {
                    Ok((n, from)) => Ok(Read::Datagram(n, from)),
                    Err(e) if quiet(&e) => Ok(Read::Nothing),
                    Err(e) => Err(Fatal(format!("receive: {e}"))),
                }
            }
            Self::Tcp(stream) => {
                stream.set_read_timeout(Some(timeout))?;
                match stream.read(buf) {
                    // The other end closed: no more telemetry (the failsafes see it go stale).
                    Ok(0) => {
                        std::thread::sleep(timeout);
                        Ok(Read::Nothing)
                    }
                    Ok(n) => Ok(Read::Chunk(n)),
                    Err(e) if quiet(&e) => Ok(Read::Nothing),
                    Err(e) => Err(Fatal(format!("receive: {e}"))),
                }
            }
            Self::Serial(port) => {
                use serialport::SerialPort as _;
                port.set_timeout(timeout.max(Duration::from_millis(1)))?;
                match port.read(buf) {
                    Ok(0) => Ok(Read::Nothing),
                    Ok(n) => Ok(Read::Chunk(n)),
                    Err(e) if quiet(&e) => Ok(Read::Nothing),
                    Err(e) => Err(Fatal(format!("receive: {e}"))),
                }
            }
        }
    }

    /// Send one frame; a failure (no route yet, a closed connection) is the stale-telemetry case
    /// ArduSub's own failsafes handle.
    fn send(&mut self, frame: &[u8]) {
        match self {
            Self::Udp {
                socket,
                dest: Some(to),
                ..
            } => {
                let _ = socket.send_to(frame, *to);
            }
            Self::Udp { dest: None, .. } => {}
            Self::Tcp(stream) => {
                let _ = stream.write_all(frame);
            }
            Self::Serial(port) => {
                let _ = port.write_all(frame);
            }
        }
    }
}

fn command_long(command: MavCmd, p1: f32, p2: f32, vehicle: link::VehicleId) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        param2: p2,
        command,
        target_system: vehicle.system,
        target_component: vehicle.component,
        ..COMMAND_LONG_DATA::default()
    })
}

// Long by design: the program's loop — receive until the period's deadline, tick, send, the
// heartbeat, arming, the exit sequence — reads best in one place.
fn run(a: &RunArgs) -> Result<ExitCode, Fatal> {
    let (controller, mission, length) = controller_and_mission(&a.controller)?;
    let duration = a.duration.or(length);
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(Fatal(format!("--duration {d}: must be > 0 s")));
    }
    if !(a.wait.is_finite() && a.wait > 0.0) {
        return Err(Fatal(format!("--wait {}: must be > 0 s", a.wait)));
    }
    let output = output_of(a)?;
    let h = controller.period();
    let settings = Settings {
        dry_run: a.dry_run,
        gcs_system_id: a.gcs_system_id,
        battery_volts: !a.fixed_volts,
        dvl_velocity: a.dvl_velocity,
        ..Settings::default()
    };
    let mut bridge = Bridge::new(settings, controller, output, mission)?;
    if let Some(config) = estimator_of(a.estimator) {
        bridge = bridge.with_estimator(&config)?;
    }
    let mut link = Link::open(&a.connect, Duration::from_secs_f64(a.wait))?;
    let mut log = match &a.log {
        Some(p) => {
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(p).map_err(|e| Fatal(format!("{}: {e}", p.display())))?,
            );
            writeln!(f, "{}", log::header())?;
            Some(f)
        }
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let clock = Instant::now();
    let now = || clock.elapsed().as_secs_f64();
    let mut next_tick = h;
    let (mut next_heartbeat, mut next_arm) = (0.0, 0.0);
    let mut buf = [0u8; 65_536];
    let mut ending: Option<usize> = None;
    let mut exit = ExitCode::SUCCESS;
    loop {
        // Receive until this period's deadline.
        loop {
            let left = next_tick - now();
            if left <= 0.0 {
                break;
            }
            match link.read(&mut buf, Duration::from_secs_f64(left.max(1e-4)))? {
                Read::Nothing => {}
                Read::Datagram(n, from) => {
                    // Reply only to the vehicle: noise or another system on the port must not
                    // redirect the overrides.
                    if bridge.receive(&buf[..n], now()) > 0
                        && let Link::Udp {
                            dest, listen: true, ..
                        } = &mut link
                    {
                        *dest = Some(from);
                    }
                }
                Read::Chunk(n) => {
                    bridge.receive_stream(&buf[..n], now());
                }
            }
        }
        let t_now = now();
        next_tick += h;
        if stop.load(Ordering::Relaxed) && ending.is_none() {
            bridge.stop();
            ending = Some(2);
        }
        let tick = bridge.tick(t_now);
        for d in &tick.send {
            link.send(d);
        }
        if let Some(f) = log.as_mut() {
            writeln!(f, "{}", log::row(&tick.record))?;
        }
        if t_now >= next_heartbeat {
            next_heartbeat = t_now + 1.0;
            if let Some(hb) = bridge.heartbeat() {
                link.send(&hb);
            }
        }
        let telemetry = bridge.telemetry();
        if !bridge.mission_started() && t_now > a.wait && ending.is_none() {
            let why = match telemetry.vehicle {
                None => format!("no ArduSub vehicle heard on {}", a.connect),
                Some(_) if !telemetry.armed || telemetry.mode != Some(MODE_MANUAL) => format!(
                    "the vehicle is not armed in MANUAL (armed: {}, mode: {:?}; arm it, or pass --arm)",
                    telemetry.armed, telemetry.mode
                ),
                Some(_) => "no usable state (ATTITUDE with LOCAL_POSITION_NED, or ODOMETRY)".into(),
            };
            eprintln!(
                "ardusub-bridge: the mission did not start within {} s: {why}",
                a.wait
            );
            return Ok(ExitCode::from(1));
        }
        if a.arm
            && !a.dry_run
            && t_now >= next_arm
            && let Some(v) = telemetry.vehicle
            && (!telemetry.armed || telemetry.mode != Some(MODE_MANUAL))
            && ending.is_none()
        {
            next_arm = t_now + 1.0;
            let msg = if telemetry.mode == Some(MODE_MANUAL) {
                command_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0, v)
            } else {
                // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ArduSub's MANUAL.
                command_long(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, MODE_MANUAL as f32, v)
            };
            if let Some(d) = bridge.message(&msg) {
                link.send(&d);
            }
        }
        // A failsafe that latched (not a signal) ends the run after its neutral is out.
        if let ardusub_bridge::watchdog::Phase::Neutral(f) = bridge.phase()
            && ending.is_none()
        {
            if f != ardusub_bridge::watchdog::Fault::Signal {
                eprintln!("ardusub-bridge: neutral: {f:?}");
                exit = ExitCode::from(1);
            }
            ending = Some(2);
        }
        if let (Some(d), Some(t)) = (duration, tick.record.t)
            && t >= d
            && ending.is_none()
        {
            bridge.stop();
            ending = Some(2);
        }
        match ending {
            // Neutral has gone out for two periods: release the channels and leave.
            Some(0) => {
                if let Some(r) = bridge.release() {
                    link.send(&r);
                }
                break;
            }
            Some(k) => ending = Some(k - 1),
            None => {}
        }
    }
    if let Some(mut f) = log {
        f.flush()?;
    }
    let c = bridge.counters();
    eprintln!(
        "ardusub-bridge: {} datagrams (or stream reads), {} messages, {} ignored datagrams, {} undecodable frames, {} foreign messages",
        c.datagrams,
        c.messages,
        c.ignored_datagrams,
        c.undecodable,
        bridge.telemetry().foreign
    );
    Ok(exit)
}
