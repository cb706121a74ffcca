//! The bridge's own latency, packet in → command out: one period's telemetry datagrams decoded
//! ([`Bridge::receive`]) and the period computed and encoded ([`Bridge::tick`]: state, the robust
//! controller's step, the failsafes, the output — the wrench mode, then the thruster mode with the
//! exact box-constrained allocator —, the RC override frame), timed over 20 000 periods each of
//! hand-made telemetry (a vehicle holding still, armed in MANUAL). Prints p50, p99 and
//! the largest, in µs, with the machine's name; a benchmark, not a test (the figures depend on
//! the machine and its load).
//!
//! cargo run --release -p ardusub-link --example latency
use ardusub_link::bridge::{Bridge, Mission, Output, Settings};
use ardusub_link::link;
use ardusub_link::mixer::WrenchMap;
use ardusub_link::thrusters::ThrusterMap;
use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavMessage, MavModeFlag,
    MavState, MavType,
};
use sg_adaptive::{Controller, ControllerConfig};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let host = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let outputs: [(&str, Output); 2] = [
        ("wrench mode", WrenchMap::bluerov2_heavy(16.0)?.into()),
        (
            "thruster mode (box-constrained LS)",
            ThrusterMap::bluerov2_heavy(
                16.0,
                thruster_allocation::AllocatorKind::BoxLeastSquares,
                9,
                [false; 8],
            )?
            .into(),
        ),
    ];
    for (name, output) in outputs {
        let (p50, p99, max, sent) = measure(output)?;
        println!(
            "{name}: packet in → command out over {PERIODS} periods ({sent} overrides sent), on \
             {host}: p50 {p50:.1} µs, p99 {p99:.1} µs, max {max:.1} µs"
        );
    }
    Ok(())
}

const PERIODS: usize = 20_000;

/// p50, p99, max (µs) and the overrides sent.
fn measure(output: Output) -> Result<(f64, f64, f64, usize), Box<dyn std::error::Error>> {
    let m = *vehicle_dynamics::VehicleModel::mass_matrix(
        &vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018(),
    );
    let controller = Controller::new(&ControllerConfig::robust(), &m)?;
    let mut bridge = Bridge::new(
        Settings {
            fresh_periods_to_start: 1,
            ..Settings::default()
        },
        controller,
        output,
        Mission::Hold,
    )?;
    let header = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let hb = link::encode(
        &header,
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: link::MODE_MANUAL,
            mavtype: MavType::MAV_TYPE_SUBMARINE,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
    )?;
    bridge.receive(&hb, 0.0);
    let periods = PERIODS;
    let mut times = Vec::with_capacity(periods);
    let mut sent = 0usize;
    for k in 0..periods {
        let now = 0.1 * (k + 1) as f64;
        let boot = 100 * (k as u32 + 1);
        // A slow drift so that the command changes every period (a new override each time).
        let z = 5.0 + 0.01 * (k as f32 * 0.01).sin();
        let att = link::encode(
            &header,
            &MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: boot,
                ..ATTITUDE_DATA::default()
            }),
        )?;
        let pos = link::encode(
            &header,
            &MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: boot,
                z,
                ..LOCAL_POSITION_NED_DATA::default()
            }),
        )?;
        let start = Instant::now();
        bridge.receive(&att, now - 0.001);
        bridge.receive(&pos, now - 0.001);
        let tick = bridge.tick(now);
        times.push(start.elapsed().as_secs_f64() * 1e6);
        sent += tick.send.len();
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Ok((at(0.5), at(0.99), times[times.len() - 1], sent))
}
