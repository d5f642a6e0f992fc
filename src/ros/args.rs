//! The ROS 2 command line (`--ros-args ... [--]`), which ros2-client does not parse but launch
//! files pass: `--params-file FILE`, `-p/--param name:=value`, `-r/--remap from:=to` (with the
//! special `__ns` and `__node`/`__name`), `--log-level [logger:=]LEVEL`, and the node's own
//! `--print-params`. Logging flags that
//! only rcl knows (`--enable-rosout-logs`, ...) are accepted and ignored.

use std::path::PathBuf;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    pub params_files: Vec<PathBuf>,
    /// `-p` overrides in command-line order (later wins), value parsed as a YAML scalar/flow.
    pub params: Vec<(String, serde_yaml_ng::Value)>,
    /// topic/service remaps `from -> to`, in order
    pub remaps: Vec<(String, String)>,
    pub namespace: Option<String>,
    pub node_name: Option<String>,
    pub log_level: Option<String>,
    /// arguments outside `--ros-args` sections
    pub other: Vec<String>,
    /// `--print-params` (inside or outside `--ros-args`): print the resolved parameters as a
    /// `ros2 param dump`-style file and exit, before any DDS traffic.
    pub print_params: bool,
}

fn split_assign(s: &str) -> Option<(&str, &str)> {
    let (a, b) = s.split_once(":=")?;
    if a.is_empty() {
        return None;
    }
    Some((a, b))
}

/// Removes a `node_name:` prefix from a rule ("slosh_node:foo:=bar" applies to that node only).
fn for_this_node<'a>(rule: &'a str, node: &str) -> Option<&'a str> {
    match rule.split_once(':') {
        Some((n, rest)) if !rest.starts_with('=') && !n.contains('/') => (n == node).then_some(rest),
        _ => Some(rule),
    }
}

impl RosArgs {
    /// Parses `args` (without the program name). `node` is the default node name, for
    /// node-prefixed rules.
    pub fn parse<I: IntoIterator<Item = String>>(args: I, node: &str) -> Result<Self, String> {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().peekable();
        let mut in_ros = false;
        while let Some(a) = it.next() {
            if a == "--print-params" {
                out.print_params = true;
                continue;
            }
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.other.push(a);
                }
                continue;
            }
            let mut value = |flag: &str| it.next().ok_or_else(|| format!("`{flag}` needs a value"));
            match a.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "--params-file" => out.params_files.push(PathBuf::from(value(&a)?)),
                "-p" | "--param" => {
                    let v = value(&a)?;
                    let Some(rule) = for_this_node(&v, node) else { continue };
                    let (name, val) = split_assign(rule).ok_or_else(|| format!("`{a} {v}`: expected name:=value"))?;
                    let parsed: serde_yaml_ng::Value = serde_yaml_ng::from_str(val)
                        .map_err(|e| format!("`{a} {v}`: value is not a YAML value ({e})"))?;
                    out.params.push((name.to_string(), parsed));
                }
                "-r" | "--remap" => {
                    let v = value(&a)?;
                    let Some(rule) = for_this_node(&v, node) else { continue };
                    let (from, to) = split_assign(rule).ok_or_else(|| format!("`{a} {v}`: expected from:=to"))?;
                    if to.is_empty() {
                        return Err(format!("`{a} {v}`: empty replacement"));
                    }
                    match from {
                        "__ns" => {
                            let ns = if to.starts_with('/') {
                                to.to_string()
                            } else {
                                format!("/{to}")
                            };
                            out.namespace = Some(ns.trim_end_matches('/').to_string()).filter(|s| !s.is_empty());
                            if out.namespace.is_none() {
                                out.namespace = Some("/".into());
                            }
                        }
                        "__node" | "__name" => out.node_name = Some(to.to_string()),
                        _ => out.remaps.push((from.to_string(), to.to_string())),
                    }
                }
                "--log-level" => {
                    let v = value(&a)?;
                    // `logger:=level` sets one logger; only ours matters here
                    let level = match split_assign(&v) {
                        Some((_, l)) => l.to_string(),
                        None => v,
                    };
                    let l = level.to_ascii_lowercase();
                    if !["debug", "info", "warn", "error", "fatal"].contains(&l.as_str()) {
                        return Err(format!(
                            "`--log-level {level}`: expected debug, info, warn, error or fatal"
                        ));
                    }
                    out.log_level = Some(if l == "fatal" { "error".into() } else { l });
                }
                "-e" | "--enclave" | "--log-config-file" | "--log-file-name" => {
                    value(&a)?;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                _ => return Err(format!("unknown ROS argument `{a}`")),
            }
        }
        Ok(out)
    }

    /// The remapped name of topic `name` (as the node spells it, relative or absolute).
    pub fn remap(&self, name: &str, namespace: &str) -> String {
        let abs = |n: &str| {
            if n.starts_with('/') {
                n.to_string()
            } else if namespace == "/" || namespace.is_empty() {
                format!("/{n}")
            } else {
                format!("{namespace}/{n}")
            }
        };
        let full = abs(name);
        for (from, to) in &self.remaps {
            if from == name || abs(from) == full {
                return to.clone();
            }
        }
        name.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<RosArgs, String> {
        RosArgs::parse(s.split_whitespace().map(String::from), "slosh_node")
    }

    #[test]
    fn full_command_line() {
        let a = p(
            "--foo --ros-args --params-file a.yaml -p solver.dx:=0.02 -p probes.x:=[0.1,0.5] \
                   -p input.source:=prescribed --param use_sim_time:=true -r __ns:=/ship -r __node:=tank1 \
                   -r platform/pose:=/nav/pose --log-level WARN --enable-rosout-logs -- bar",
        )
        .unwrap();
        assert_eq!(a.params_files, vec![PathBuf::from("a.yaml")]);
        assert_eq!(a.params[0], ("solver.dx".into(), serde_yaml_ng::Value::from(0.02)));
        assert_eq!(
            a.params[1].1,
            serde_yaml_ng::from_str::<serde_yaml_ng::Value>("[0.1, 0.5]").unwrap()
        );
        assert_eq!(a.params[2].1, serde_yaml_ng::Value::from("prescribed"));
        assert_eq!(a.params[3].1, serde_yaml_ng::Value::from(true));
        assert_eq!(a.namespace.as_deref(), Some("/ship"));
        assert_eq!(a.node_name.as_deref(), Some("tank1"));
        assert_eq!(a.remaps, vec![("platform/pose".into(), "/nav/pose".into())]);
        assert_eq!(a.log_level.as_deref(), Some("warn"));
        assert_eq!(a.other, vec!["--foo".to_string(), "bar".to_string()]);
        assert_eq!(a.remap("platform/pose", "/ship"), "/nav/pose");
        assert_eq!(a.remap("/ship/platform/pose", "/ship"), "/nav/pose");
        assert_eq!(a.remap("loads", "/ship"), "loads");
    }

    #[test]
    fn node_prefixed_rules_and_errors() {
        let a = p("--ros-args -p other_node:x:=1 -p slosh_node:run.output_rate:=20.0 -r __ns:=ship/").unwrap();
        assert_eq!(
            a.params,
            vec![("run.output_rate".into(), serde_yaml_ng::Value::from(20.0))]
        );
        assert_eq!(a.namespace.as_deref(), Some("/ship"));
        assert!(p("--ros-args -p solver.dx").unwrap_err().contains("name:=value"));
        assert!(p("--ros-args --params-file").unwrap_err().contains("needs a value"));
        assert!(p("--ros-args --bogus").unwrap_err().contains("unknown"));
        assert!(p("--ros-args --log-level loud").is_err());
        assert_eq!(
            p("--ros-args --log-level rcl:=debug").unwrap().log_level.as_deref(),
            Some("debug")
        );
        // outside --ros-args nothing is interpreted
        assert_eq!(p("-p a:=1").unwrap().params, vec![]);
    }
}
