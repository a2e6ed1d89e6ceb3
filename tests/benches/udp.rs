//! `sim serve` with the bot over loopback UDP: control ticks per second in
//! lockstep (each tick: sensors out, the bot's answer back). Real TORCS with
//! one SCR car in lockstep measured about 7,200 ticks/s on this machine
//! (shared/DESIGN.md); where TORCS is installed the torcs/ race script
//! measures it again.

fn main() {
    for track in ["opgd-speedway", "g-track-1"] {
        if sim::Track::load(track).is_err() {
            println!("{track}: not available (torcs-data missing), skipped");
            continue;
        }
        let (ports, server) = tests::race::start_server(track, 2, 1);
        let summary = tests::race::drive(ports[0]).join().expect("bot");
        let report = server.join().expect("server");
        println!(
            "{track:<14} sim serve + bot over UDP: {} ticks in {:.2} s = {:.0} ticks/s; bot compute p50 {:.1} us, p99 {:.1} us",
            report.ticks,
            report.wall_s,
            report.ticks_per_second(),
            summary.compute.p50_us,
            summary.compute.p99_us
        );
    }
}
