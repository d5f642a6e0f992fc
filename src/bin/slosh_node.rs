//! slosh_node: the ROS 2 node (README "The ROS 2 node"). Start it through scripts/netns.sh on
//! shared machines so DDS stays on loopback.

/// mimalloc: per-step work arrays are allocated from parallel tasks (README "Benchmark");
/// counted, for the live heap in `/diagnostics`.
#[global_allocator]
static GLOBAL: slosh::heap::Counting<mimalloc::MiMalloc> = slosh::heap::Counting(mimalloc::MiMalloc);

fn main() {
    // freed memory goes back to the OS at once (heap.rs, README "Soak and faults")
    // SAFETY: the first statement of main: no other thread exists yet
    unsafe { slosh::heap::purge_promptly() };
    // the recorder (SPEC §7): opened from the resolved configuration's `record:` section, it
    // sees every subscribed and published message through the tap
    let code = slosh::ros::node::main_with_tap(Box::new(|cfg, _node, resolved_yaml| {
        if !cfg.record.enabled {
            tracing::info!("recording off (record.enabled: false)");
            return Ok(std::sync::Arc::new(slosh::ros::NoTap));
        }
        let tap = slosh::ros::record_tap::RecordTap::open(&cfg.record, resolved_yaml)
            .map_err(|e| format!("recording: {e}"))?;
        Ok(std::sync::Arc::new(tap))
    }));
    // exit without tearing DDS down: peers see the participant go through its lease
    std::process::exit(code);
}
