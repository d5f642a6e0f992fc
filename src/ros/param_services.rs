//! The node's own rcl_interfaces parameter services, polled on the I/O thread. Our own rather
//! than ros2-client's: its describe has no descriptions, and a set must be validated as a whole
//! configuration (and refused with the reason) before the solver thread sees it.

use super::params::{NodeParams, PType, ParamSet};
use super::qos::reliable_qos;
use super::wall_ns;
use crate::config::Config;
use ros2_client::builtin_interfaces::Time;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{Name, Node, Publisher, Server, ServiceMapping, ServiceTypeName};
use serde_yaml_ng::Value;
use std::sync::Mutex;
use tracing::{info, warn};

type Srv<Q, R> = Server<Q, R>;
/// A thread's live-parameter slot (`solver_loop::Live`).
type Live = Mutex<Option<(Config, NodeParams)>>;

pub(crate) struct ParamServices {
    get: Srv<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Srv<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Srv<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Srv<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    list: Srv<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    describe: Srv<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
    /// `/parameter_events`: one rcl_interfaces/ParameterEvent per accepted change.
    events: Publisher<raw::ParameterEvent>,
    fqn: String,
}

fn to_raw(v: &Value, ty: PType) -> raw::ParameterValue {
    let mut r = raw::ParameterValue {
        ptype: ty as u8,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: vec![],
        bool_array: vec![],
        int_array: vec![],
        double_array: vec![],
        string_array: vec![],
    };
    let seq = || v.as_sequence().cloned().unwrap_or_default();
    match ty {
        PType::Bool => r.boolean_value = v.as_bool().unwrap_or(false),
        PType::Integer => r.int_value = v.as_i64().unwrap_or(0),
        PType::Double => r.double_value = v.as_f64().unwrap_or(f64::NAN),
        PType::String => r.string_value = v.as_str().unwrap_or("").to_string(),
        PType::BoolArray => r.bool_array = seq().iter().filter_map(|x| x.as_bool()).collect(),
        PType::IntegerArray => r.int_array = seq().iter().filter_map(|x| x.as_i64()).collect(),
        PType::DoubleArray => r.double_array = seq().iter().filter_map(|x| x.as_f64()).collect(),
        PType::StringArray => r.string_array = seq().iter().filter_map(|x| x.as_str().map(str::to_string)).collect(),
    }
    r
}

fn from_raw(r: &raw::ParameterValue) -> Result<Value, String> {
    use raw::ParameterType as T;
    Ok(match r.ptype {
        T::BOOL => Value::from(r.boolean_value),
        T::INTEGER => Value::from(r.int_value),
        T::DOUBLE => Value::from(r.double_value),
        T::STRING => Value::from(r.string_value.clone()),
        T::BOOL_ARRAY => Value::Sequence(r.bool_array.iter().map(|b| Value::from(*b)).collect()),
        T::INTEGER_ARRAY => Value::Sequence(r.int_array.iter().map(|b| Value::from(*b)).collect()),
        T::DOUBLE_ARRAY => Value::Sequence(r.double_array.iter().map(|b| Value::from(*b)).collect()),
        T::STRING_ARRAY => Value::Sequence(r.string_array.iter().map(|b| Value::from(b.clone())).collect()),
        T::NOT_SET => return Err("parameters cannot be undeclared (NOT_SET)".into()),
        t => return Err(format!("parameter type {t} is not supported")),
    })
}

fn set_result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

impl ParamServices {
    /// Creates the six services under the node's fully qualified name, and the writer of
    /// `events_topic` (`/parameter_events`) with rclcpp's QoS for it (reliable, volatile, depth
    /// 1000: rmw_qos_profile_parameter_events).
    pub(crate) fn new(node: &mut Node, fqn: &str, events_topic: &rustdds::Topic) -> Result<Self, String> {
        let qos = reliable_qos(10);
        let events = node
            .create_publisher(events_topic, Some(reliable_qos(1000)))
            .map_err(|e| format!("/parameter_events: {e:?}"))?;
        macro_rules! srv {
            ($name:expr, $ty:expr) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::new(fqn, $name).map_err(|e| format!("service {fqn}/{}: {e:?}", $name))?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| format!("service {fqn}/{}: {e:?}", $name))?
            };
        }
        Ok(Self {
            get: srv!("get_parameters", "GetParameters"),
            types: srv!("get_parameter_types", "GetParameterTypes"),
            set: srv!("set_parameters", "SetParameters"),
            set_atomic: srv!("set_parameters_atomically", "SetParametersAtomically"),
            list: srv!("list_parameters", "ListParameters"),
            describe: srv!("describe_parameters", "DescribeParameters"),
            events,
            fqn: fqn.to_string(),
        })
    }

    /// Answers pending requests; true if there were any. An accepted change goes into every
    /// slot of `live` (the solver's and the linear thread's).
    pub(crate) fn poll(&self, params: &mut ParamSet, live: &[&Live]) -> bool {
        let mut busy = false;
        let reply = |r: Result<(), ros2_client::ros2::WriteError<()>>| {
            if let Err(e) = r {
                warn!("parameter service reply: {e:?}");
            }
        };
        while let Ok(Some((id, req))) = self.get.receive_request() {
            busy = true;
            let values = get_values(params, &req.names);
            reply(self.get.send_response(id, rcl::GetParametersResponse { values }));
        }
        while let Ok(Some((id, req))) = self.types.receive_request() {
            busy = true;
            let values = req
                .names
                .iter()
                .map(|n| params.decls.get(n).map(|d| d.ty as u8).unwrap_or(0))
                .collect();
            reply(self.types.send_response(id, rcl::GetParameterTypesResponse { values }));
        }
        while let Ok(Some((id, req))) = self.list.receive_request() {
            busy = true;
            let (names, prefixes) = params.list(&req.prefixes, req.depth);
            reply(self.list.send_response(
                id,
                rcl::ListParametersResponse {
                    result: rcl::ListParametersResult { names, prefixes },
                },
            ));
        }
        while let Ok(Some((id, req))) = self.describe.receive_request() {
            busy = true;
            let values = req
                .names
                .iter()
                .map(|n| match params.decls.get(n) {
                    Some(d) => raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: d.ty as u8,
                        description: d.description.clone(),
                        additional_constraints: if d.live {
                            "may change while the node runs".into()
                        } else {
                            "structural: set at start (parameter file or -p), refused at run time".into()
                        },
                        read_only: !d.live,
                        dynamic_typing: false,
                        floating_point_range: vec![],
                        integer_range: vec![],
                    },
                    None => raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: 0,
                        description: "not declared by this node".into(),
                        additional_constraints: String::new(),
                        read_only: true,
                        dynamic_typing: false,
                        floating_point_range: vec![],
                        integer_range: vec![],
                    },
                })
                .collect();
            reply(
                self.describe
                    .send_response(id, rcl::DescribeParametersResponse { values }),
            );
        }
        while let Ok(Some((id, req))) = self.set.receive_request() {
            busy = true;
            let results = set_each(params, live, &req.parameter);
            // as rclcpp does: one event per accepted parameter, in order
            for (p, r) in req.parameter.iter().zip(&results) {
                if r.successful {
                    self.publish_event(changed(params, std::slice::from_ref(p)));
                }
            }
            reply(self.set.send_response(id, rcl::SetParametersResponse { results }));
        }
        while let Ok(Some((id, req))) = self.set_atomic.receive_request() {
            busy = true;
            let result = set_atomically(params, live, &req.parameter);
            if result.successful {
                self.publish_event(changed(params, &req.parameter));
            }
            reply(
                self.set_atomic
                    .send_response(id, rcl::SetParametersAtomicallyResponse { result }),
            );
        }
        busy
    }

    fn publish_event(&self, changed_parameters: Vec<raw::Parameter>) {
        let ev = raw::ParameterEvent {
            stamp: Time::from_nanos(wall_ns()),
            node: self.fqn.clone(),
            new_parameters: vec![],
            changed_parameters,
            deleted_parameters: vec![],
        };
        if let Err(e) = self.events.publish(ev) {
            warn!("/parameter_events publish: {e:?}");
        }
    }
}

/// A ParameterEvent's `changed_parameters` for accepted sets: each value as the node holds it
/// (its declared type: an integer sent for a double parameter is reported as the double).
fn changed(params: &ParamSet, accepted: &[raw::Parameter]) -> Vec<raw::Parameter> {
    accepted
        .iter()
        .filter_map(|p| {
            let ty = params.decls.get(&p.name)?.ty;
            Some(raw::Parameter {
                name: p.name.clone(),
                value: to_raw(&from_raw(&p.value).ok()?, ty),
            })
        })
        .collect()
}

/// GetParameters: the value of each name as the node holds it, NOT_SET for a name it does not
/// declare.
fn get_values(params: &ParamSet, names: &[String]) -> Vec<raw::ParameterValue> {
    names
        .iter()
        .map(|n| match (params.values.get(n), params.decls.get(n)) {
            (Some(v), Some(d)) => to_raw(v, d.ty),
            _ => ros2_client::ParameterValue::NotSet.into(),
        })
        .collect()
}

/// One set, validated as a whole: the new values into `params` and the new configuration into
/// every slot of `live`, or, refused, nothing changed and the reason.
fn apply(params: &mut ParamSet, live: &[&Live], changes: Vec<(String, Value)>) -> Result<(), String> {
    let (values, cfg, np) = params.try_set(&changes)?;
    params.values = values;
    for (k, _) in &changes {
        info!(
            "parameter {k} set to {}",
            serde_yaml_ng::to_string(&params.values[k]).unwrap_or_default().trim()
        );
    }
    for slot in live {
        *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some((cfg.clone(), np.clone()));
    }
    Ok(())
}

/// SetParameters: each parameter on its own, in order.
fn set_each(params: &mut ParamSet, live: &[&Live], req: &[raw::Parameter]) -> Vec<raw::SetParametersResult> {
    req.iter()
        .map(|p| {
            let r = from_raw(&p.value).and_then(|v| apply(params, live, vec![(p.name.clone(), v)]));
            if let Err(e) = &r {
                warn!("set {} refused: {e}", p.name);
            }
            set_result(r)
        })
        .collect()
}

/// SetParametersAtomically: all of them or none.
fn set_atomically(params: &mut ParamSet, live: &[&Live], req: &[raw::Parameter]) -> raw::SetParametersResult {
    let r = req
        .iter()
        .map(|p| from_raw(&p.value).map(|v| (p.name.clone(), v)))
        .collect::<Result<Vec<_>, String>>()
        .and_then(|changes| apply(params, live, changes));
    if let Err(e) = &r {
        warn!("atomic set refused: {e}");
    }
    set_result(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_report_each_accepted_value_in_its_declared_type() {
        let params = ParamSet::declare();
        let p = |name: &str, v: Value, ty| raw::Parameter {
            name: name.into(),
            value: to_raw(&v, ty),
        };
        let sent = [
            p("run.output_rate", Value::from(10i64), PType::Integer),
            p("no.such.parameter", Value::from(1.0), PType::Double),
            p("linear.modes", Value::from(3i64), PType::Integer),
        ];
        let ch = changed(&params, &sent);
        let got: Vec<_> = ch
            .iter()
            .map(|c| (c.name.as_str(), c.value.ptype, c.value.double_value, c.value.int_value))
            .collect();
        assert_eq!(
            got,
            [
                ("run.output_rate", PType::Double as u8, 10.0, 0),
                ("linear.modes", PType::Integer as u8, 0.0, 3)
            ]
        );
    }

    #[test]
    fn values_round_trip_through_the_ros_representation() {
        let cases = [
            (Value::from(true), PType::Bool),
            (Value::from(-7i64), PType::Integer),
            (Value::from(0.25), PType::Double),
            (Value::from("odometry"), PType::String),
            (
                Value::Sequence(vec![Value::from(0.1), Value::from(0.5)]),
                PType::DoubleArray,
            ),
            (
                Value::Sequence(vec![Value::from("a"), Value::from("b")]),
                PType::StringArray,
            ),
            (
                Value::Sequence(vec![Value::from(1i64), Value::from(2i64)]),
                PType::IntegerArray,
            ),
            (Value::Sequence(vec![Value::from(false)]), PType::BoolArray),
        ];
        for (v, ty) in cases {
            let r = to_raw(&v, ty);
            assert_eq!(r.ptype, ty as u8);
            assert_eq!(from_raw(&r).unwrap(), v, "{ty:?}");
        }
    }

    #[test]
    fn unset_and_unknown_types_are_refused_with_a_reason() {
        let mut r = to_raw(&Value::from(1.0), PType::Double);
        r.ptype = raw::ParameterType::NOT_SET;
        assert_eq!(from_raw(&r).unwrap_err(), "parameters cannot be undeclared (NOT_SET)");
        r.ptype = 42;
        assert_eq!(from_raw(&r).unwrap_err(), "parameter type 42 is not supported");
        let res = set_result(Err("no".into()));
        assert!(!res.successful);
        assert_eq!(res.reason, "no");
        assert!(set_result(Ok(())).successful);
    }
}

#[cfg(test)]
#[path = "param_services_proptests.rs"]
mod proptests;
