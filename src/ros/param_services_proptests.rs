//! Property tests of the parameter services' handlers (`super`: what `ParamServices::poll`
//! calls for SetParameters, SetParametersAtomically and GetParameters), without DDS: any name
//! (declared or not), any ROS parameter type code with any contents in every field (NaN, Inf,
//! huge and extreme values, empty and mixed arrays, strings YAML reads specially), and the
//! current value of any declared parameter sent back. Every answer is a success or a refusal
//! with a reason that says what is wrong; a refusal leaves the values and the threads'
//! live-parameter slots as they were; a success stores the value as the node normalises it
//! (integers where doubles are declared become doubles), GetParameters returns exactly that,
//! and both slots hold the configuration the values resolve to.

use super::*;
use crate::ros::params::Decl;
use proptest::collection::vec;
use proptest::prelude::*;
use raw::ParameterType as T;

fn double() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -1.0..100.0f64,
        2 => 0.0..1.0f64,
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::MAX),
            Just(-f64::MAX),
            Just(f64::MIN_POSITIVE),
            Just(5e-324),
            Just(-0.0),
            Just(1e300),
        ],
    ]
}

fn integer() -> impl Strategy<Value = i64> {
    prop_oneof![6 => -3..300i64, 1 => any::<i64>(), 1 => Just(i64::MIN), 1 => Just(i64::MAX)]
}

fn string() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => prop_oneof![
            Just(""),
            Just("pose_twist"),
            Just("prescribed"),
            Just("left"),
            Just("~"),
            Just("null"),
            Just("true"),
            Just(".nan"),
            Just("1e3"),
            Just("- a"),
            Just("a: b"),
            Just("'\"{}[]#&*!|>%@`"),
            Just("a\0b"),
            Just("line\nbreak"),
        ]
        .prop_map(String::from),
        1 => any::<String>(),
    ]
}

/// A ROS parameter value: a type code (the nine types, NOT_SET, any byte) and random contents
/// in every field, not only the one the type names.
fn raw_value() -> impl Strategy<Value = raw::ParameterValue> {
    (
        prop_oneof![12 => 1..=9u8, 1 => Just(T::NOT_SET), 1 => any::<u8>()],
        (any::<bool>(), integer(), double(), string()),
        (
            vec(any::<u8>(), 0..3),
            vec(any::<bool>(), 0..4),
            vec(integer(), 0..4),
            vec(double(), 0..4),
            vec(string(), 0..3),
        ),
    )
        .prop_map(|(ptype, (b, i, d, s), (ba, bb, ia, da, sa))| raw::ParameterValue {
            ptype,
            boolean_value: b,
            int_value: i,
            double_value: d,
            string_value: s,
            byte_array: ba,
            bool_array: bb,
            int_array: ia,
            double_array: da,
            string_array: sa,
        })
}

/// One parameter of a request: a value for a name, or the current value of a declared name
/// (as GetParameters returns it) sent back.
#[derive(Clone, Debug)]
enum Req {
    Value(String, raw::ParameterValue),
    Current(String),
}

fn declared() -> Vec<String> {
    ParamSet::declare().decls.into_keys().collect()
}

fn name() -> impl Strategy<Value = String> {
    let d = declared();
    prop_oneof![
        8 => prop::sample::select(d.clone()),
        // the live ones more often: they are the ones a set can change
        4 => prop::sample::select(d.iter().filter(|n| crate::ros::params::is_live(n)).cloned().collect::<Vec<_>>()),
        1 => prop::sample::select(d.clone()).prop_map(|n| format!("{n}.x")),
        1 => prop::sample::select(d).prop_map(|n| n.rsplit_once('.').map(|(a, _)| a.to_string()).unwrap_or(n)),
        1 => "[a-z_.]{0,16}",
        1 => any::<String>(),
    ]
}

fn req() -> impl Strategy<Value = Req> {
    let decls = ParamSet::declare().decls;
    prop_oneof![
        // half of them with the declared type code (else any)
        5 => (name(), raw_value(), any::<bool>()).prop_map(move |(n, mut v, typed)| {
            if let (true, Some(d)) = (typed, decls.get(&n)) {
                v.ptype = d.ty as u8;
            }
            Req::Value(n, v)
        }),
        1 => prop::sample::select(declared()).prop_map(Req::Current),
    ]
}

/// The request's parameters; the current values are read with GetParameters now.
fn parameters(p: &ParamSet, req: &[Req]) -> Vec<raw::Parameter> {
    req.iter()
        .map(|r| match r {
            Req::Value(name, value) => raw::Parameter {
                name: name.clone(),
                value: value.clone(),
            },
            Req::Current(name) => raw::Parameter {
                name: name.clone(),
                value: get_values(p, std::slice::from_ref(name)).remove(0),
            },
        })
        .collect()
}

/// What the node holds: the values and both live slots (Debug text: NaN-safe and exact).
fn held(p: &ParamSet, live: &[Live; 2]) -> String {
    let slots: Vec<_> = live.iter().map(|s| s.lock().unwrap().clone()).collect();
    format!("{:?} {slots:?}", p.values)
}

/// The value stored for `v` sent to a parameter declared `d`, as the node normalises it
/// (integers to doubles where doubles are declared; an empty array of any type for any array
/// type), if the type is one it takes.
fn normalised(v: &raw::ParameterValue, d: &Decl) -> Option<raw::ParameterValue> {
    let mut out = to_raw(&Value::Null, d.ty);
    let ints = |a: &[i64]| a.iter().map(|&i| i as f64).collect::<Vec<_>>();
    let empty = |t: u8| match t {
        T::BOOL_ARRAY => v.bool_array.is_empty(),
        T::INTEGER_ARRAY => v.int_array.is_empty(),
        T::DOUBLE_ARRAY => v.double_array.is_empty(),
        T::STRING_ARRAY => v.string_array.is_empty(),
        _ => false,
    };
    match (d.ty, v.ptype) {
        (PType::Bool, T::BOOL) => out.boolean_value = v.boolean_value,
        (PType::Integer, T::INTEGER) => out.int_value = v.int_value,
        (PType::Double, T::DOUBLE) => out.double_value = v.double_value,
        (PType::Double, T::INTEGER) => out.double_value = v.int_value as f64,
        (PType::String, T::STRING) => out.string_value = v.string_value.clone(),
        (PType::BoolArray, T::BOOL_ARRAY) => out.bool_array = v.bool_array.clone(),
        (PType::IntegerArray, T::INTEGER_ARRAY) => out.int_array = v.int_array.clone(),
        (PType::DoubleArray, T::DOUBLE_ARRAY) => out.double_array = v.double_array.clone(),
        (PType::StringArray, T::STRING_ARRAY) => out.string_array = v.string_array.clone(),
        (PType::DoubleArray, T::INTEGER_ARRAY) => out.double_array = ints(&v.int_array),
        (PType::BoolArray | PType::IntegerArray | PType::StringArray | PType::DoubleArray, t) if empty(t) => {}
        _ => return None,
    }
    Some(out)
}

/// Field by field (Debug text: exact for doubles, NaN included).
fn same(a: &raw::ParameterValue, b: &raw::ParameterValue) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

/// A refusal says what is wrong: it names the parameter, the configuration key at fault or the
/// type code.
fn clear(reason: &str, name: &str) -> bool {
    let r = reason.trim();
    !r.is_empty()
        && (r.contains(&format!("`{name}`"))
            || r.contains("config key `")
            || r.contains("parameter `")
            || r.contains("parameter type")
            || r.contains("NOT_SET"))
}

/// After a successful set of `sent`: each value stored as normalised and read back so, every
/// double finite, both slots holding what the values resolve to.
fn check_stored(p: &ParamSet, live: &[Live; 2], sent: &[raw::Parameter]) -> Result<(), TestCaseError> {
    let names: Vec<String> = sent.iter().map(|s| s.name.clone()).collect();
    let got = get_values(p, &names);
    // a name set twice in one atomic request keeps the last value
    for (k, s) in sent.iter().enumerate() {
        if sent[k + 1..].iter().any(|later| later.name == s.name) {
            continue;
        }
        let d = &p.decls[&s.name];
        let want = normalised(&s.value, d);
        prop_assert!(want.is_some(), "{} ({:?}) took type {}", s.name, d.ty, s.value.ptype);
        prop_assert!(
            same(&got[k], want.as_ref().unwrap()),
            "{}: {:?} read back as {:?}",
            s.name,
            s.value,
            got[k]
        );
        let doubles = got[k].double_array.iter().chain([&got[k].double_value]);
        prop_assert!(doubles.clone().all(|x| x.is_finite()), "{} took {:?}", s.name, got[k]);
    }
    let resolved = p.resolve().map_err(TestCaseError::fail)?;
    for slot in live {
        let held = slot.lock().unwrap().clone();
        prop_assert_eq!(held.as_ref(), Some(&resolved));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    /// SetParameters, a sequence of requests of one to four parameters each: one result per
    /// parameter, each a success without a reason or a refusal with a clear one; the request
    /// does what its parameters sent one by one do (each is its own set); a current value sent
    /// back is taken (unless an earlier parameter of the request changed something).
    #[test]
    fn set_parameters_answers_each_parameter_as_its_own_set(
        requests in vec(vec(req(), 1..5), 1..6),
    ) {
        let mut p = ParamSet::declare();
        let live = [Mutex::new(None), Mutex::new(None)];
        let slots = [&live[0], &live[1]];
        for r in requests {
            let sent = parameters(&p, &r);
            let mut one_by_one = p.clone();
            let live2 = [Mutex::new(live[0].lock().unwrap().clone()), Mutex::new(live[1].lock().unwrap().clone())];
            let singles: Vec<_> = sent
                .iter()
                .map(|s| set_each(&mut one_by_one, &[&live2[0], &live2[1]], std::slice::from_ref(s)).remove(0))
                .collect();
            let results = set_each(&mut p, &slots, &sent);
            prop_assert_eq!(results.len(), sent.len());
            prop_assert_eq!(held(&p, &live), held(&one_by_one, &live2));
            let mut changed = false;
            for (k, (s, res)) in sent.iter().zip(&results).enumerate() {
                prop_assert_eq!((res.successful, &res.reason), (singles[k].successful, &singles[k].reason));
                if res.successful {
                    prop_assert!(res.reason.is_empty(), "{}", res.reason);
                } else {
                    prop_assert!(clear(&res.reason, &s.name), "{}: reason {:?}", s.name, res.reason);
                    prop_assert!(changed || !matches!(r[k], Req::Current(_)), "{} sent back as read, refused: {}", s.name, res.reason);
                }
                changed |= res.successful;
            }
            if let (Some(s), Some(true)) = (sent.last(), results.last().map(|r| r.successful)) {
                check_stored(&p, &live, std::slice::from_ref(s))?;
            }
        }
    }

    /// Each parameter on its own: refused, nothing the node holds changes; accepted, it is
    /// stored and read back as normalised.
    #[test]
    fn a_refused_set_changes_nothing_and_an_accepted_one_reads_back(
        setup in vec(req(), 0..4),
        one in req(),
    ) {
        let mut p = ParamSet::declare();
        let live = [Mutex::new(None), Mutex::new(None)];
        let slots = [&live[0], &live[1]];
        let sent = parameters(&p, &setup);
        set_each(&mut p, &slots, &sent);
        let sent = parameters(&p, std::slice::from_ref(&one));
        let before = held(&p, &live);
        let res = set_each(&mut p, &slots, &sent).remove(0);
        if res.successful {
            prop_assert!(res.reason.is_empty());
            check_stored(&p, &live, &sent)?;
        } else {
            prop_assert!(!matches!(one, Req::Current(_)), "sent back as read, refused: {}", res.reason);
            prop_assert!(clear(&res.reason, &sent[0].name), "{}: reason {:?}", sent[0].name, res.reason);
            prop_assert_eq!(held(&p, &live), before);
        }
    }

    /// SetParametersAtomically: all or nothing.
    #[test]
    fn an_atomic_set_takes_all_or_nothing(
        setup in vec(req(), 0..4),
        request in vec(req(), 0..5),
    ) {
        let mut p = ParamSet::declare();
        let live = [Mutex::new(None), Mutex::new(None)];
        let slots = [&live[0], &live[1]];
        let sent = parameters(&p, &setup);
        set_each(&mut p, &slots, &sent);
        let sent = parameters(&p, &request);
        let before = held(&p, &live);
        let res = set_atomically(&mut p, &slots, &sent);
        if res.successful {
            prop_assert!(res.reason.is_empty());
            check_stored(&p, &live, &sent)?;
        } else {
            prop_assert!(!request.iter().all(|r| matches!(r, Req::Current(_))), "sent back as read, refused: {}", res.reason);
            prop_assert!(sent.iter().any(|s| clear(&res.reason, &s.name)), "reason {:?}", res.reason);
            prop_assert_eq!(held(&p, &live), before);
        }
    }

    /// GetParameters: a declared name reads with its declared type, any other as NOT_SET.
    #[test]
    fn get_parameters_reads_declared_names_typed_and_others_not_set(names in vec(name(), 0..8)) {
        let p = ParamSet::declare();
        let got = get_values(&p, &names);
        prop_assert_eq!(got.len(), names.len());
        for (n, v) in names.iter().zip(&got) {
            let want = p.decls.get(n).map(|d| d.ty as u8).unwrap_or(T::NOT_SET);
            prop_assert_eq!(v.ptype, want, "{}", n);
        }
    }
}
