//! One communication step (h = 0.01 s) of a 120-vehicle fleet on the deck.
//! Run: `cargo bench -p vbww-vehicle --bench fleet`.
//!
//! Every case prints the wall-clock median (bench-util) and a cpu-time line: on this shared
//! machine the wall-clock median includes the time other processes held the core, the cpu time
//! of the benchmark thread does not (the modal bench's `cpu time` line; here from
//! `/proc/thread-self/schedstat`, nanoseconds, over a run of about one second).

use std::time::Duration;

use vbww_bench_util::{human, report, time_per_call};
use vbww_layout::BridgeLayout;
use vbww_vehicle::{Fleet, FleetSpec};

/// On-cpu time of this thread (ns): first field of `/proc/thread-self/schedstat` (Linux,
/// needs schedstats; `None` elsewhere).
fn thread_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    stat.split_whitespace().next()?.parse().ok()
}

/// Mean cpu time per call (ns) over enough calls for about one second of running: the
/// kernel updates the counter at scheduler ticks (a few ms), so short samples would read 0 or
/// one tick; over ~1 s the tick granularity is below 1 %. `wall` (the wall-clock median)
/// sizes the run.
fn cpu_per_call<F: FnMut()>(wall: Duration, mut f: F) -> Option<f64> {
    let calls = (1.0 / wall.as_secs_f64().max(1e-9)).ceil() as u64;
    let start = thread_cpu_ns()?;
    for _ in 0..calls {
        f();
    }
    Some((thread_cpu_ns()? - start) as f64 / calls as f64)
}

fn report_cpu(name: &str, cpu: Option<f64>) {
    if let Some(ns) = cpu {
        println!(
            "bench {name}: cpu time {} per call (mean over ~1 s, this thread)",
            human(Duration::from_nanos(ns as u64))
        );
    }
}

fn fleet_of(types: &[&str]) -> Fleet {
    let layout = BridgeLayout::prototype();
    // 30 vehicles per lane in lanes 1, 2, 4, 5 (120), lead 100 m onto the deck (negative
    // start distance), so every contact is on the bridge and every path is exercised.
    let mut spec = FleetSpec::platoon("light_truck", 1, 30, 30.0, 15.0, -1000.0).expect("valid");
    let mut vehicles = Vec::new();
    for (n, lane) in [1, 2, 4, 5].into_iter().enumerate() {
        let name = types[n % types.len()];
        let mut p = FleetSpec::platoon(name, lane, 30, 30.0, 15.0, -1000.0).expect("valid");
        vehicles.append(&mut p.vehicles);
    }
    spec.vehicles = vehicles;
    Fleet::new(&spec, &layout, 1).expect("valid fleet")
}

fn bench(name: &str, mut fleet: Fleet) {
    let mut outputs = fleet.new_outputs();
    // Input frames prepared outside the timed loop (bridge motion and wind histories).
    let frames: Vec<_> = (0..64)
        .map(|n| {
            let t = 0.01 * n as f64;
            let mut inputs = fleet.new_inputs();
            for (k, c) in inputs.contacts.iter_mut().enumerate() {
                let phase = 0.4 * t + k as f64 * 0.01;
                c.w = 0.05 * phase.sin();
                c.wdot = 0.02 * phase.cos();
                c.v = 0.02 * (0.3 * t).sin();
                c.vdot = 0.006 * (0.3 * t).cos();
            }
            for v in inputs.vehicles.iter_mut() {
                v.wind_u = 10.0 + (1.3 * t).sin();
                v.wind_w = 0.3;
            }
            inputs
        })
        .collect();
    let mut n = 0;
    let substeps: usize = (0..fleet.vehicle_count())
        .map(|i| fleet.substeps(i, 0.01))
        .sum();
    let mut step = || {
        n += 1;
        fleet
            .step(0.01, &frames[n % frames.len()], &mut outputs)
            .expect("step");
    };
    let timing = time_per_call(31, 20, &mut step);
    let cpu = cpu_per_call(timing.median, &mut step);
    report(
        &format!(
            "{name} ({} vehicles, {substeps} vehicle sub-steps per step)",
            fleet.vehicle_count()
        ),
        &timing,
    );
    report_cpu(name, cpu);
    std::hint::black_box(&outputs);
}

fn single_model() {
    use vbww_vehicle::{
        SpatialVehicle, StepExcitation, VehicleModel, VehicleResponse, VehicleSpec,
    };
    let mut model = SpatialVehicle::new(&VehicleSpec::light_truck()).expect("valid");
    let mut out = VehicleResponse::default();
    let mut ex = StepExcitation::default();
    let mut n = 0u64;
    let mut step = || {
        n += 1;
        ex.ground[0].z = 1e-3 * ((n % 7) as f64);
        model.step(0.01, &ex, &mut out).expect("step");
    };
    let timing = time_per_call(31, 2000, &mut step);
    let cpu = cpu_per_call(timing.median, &mut step);
    let name = "one 13-DOF model step (no fleet)";
    report(name, &timing);
    report_cpu(name, cpu);
    std::hint::black_box(&out);
}

fn main() {
    single_model();
    bench(
        "fleet step h=0.01 120 light trucks",
        fleet_of(&["light_truck"]),
    );
    bench(
        "fleet step h=0.01 60 trucks + 60 sedans",
        fleet_of(&["light_truck", "sedan_car"]),
    );
    bench("fleet step h=0.01 120 sedans", fleet_of(&["sedan_car"]));
}
