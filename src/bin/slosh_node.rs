//! slosh_node: the ROS 2 node (README "The ROS 2 node"). Start it through scripts/netns.sh on
//! shared machines so DDS stays on loopback.

fn main() {
    // the recorder (SPEC §7) plugs in here: open it from the resolved configuration, return it as the tap
    let code = slosh::ros::node::main_with_tap(Box::new(|_cfg, _node, _resolved_yaml| {
        Ok(std::sync::Arc::new(slosh::ros::NoTap))
    }));
    // exit without tearing DDS down: peers see the participant go through its lease
    std::process::exit(code);
}
