use super::*;
use crate::record::schema;

/// Reference hashes of the standard types, from the `type_hashes` entries (first = the type
/// itself) of the JSON files rosidl_generator_type_description installed for ROS 2 Kilted
/// (`.venv/share/<pkg>/msg/<Type>.json`; builtin_interfaces 2.3.0, the wheels the rclpy tests
/// use). std_msgs/msg/String and rcl_interfaces/msg/Log also appear, with the same values, in
/// ros2-client 0.12.1 (src/zenoh_backend/type_hash.rs `known_type_hash` and
/// src/zenoh_backend/jazzy_types.rs `LOCKED`), taken there from the Jazzy share JSON files.
const INSTALLED: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    ),
    (
        "std_msgs/msg/Header",
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    ),
    (
        "geometry_msgs/msg/Point",
        "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    ),
    (
        "geometry_msgs/msg/Pose",
        "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    ),
    (
        "geometry_msgs/msg/Vector3",
        "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    ),
    (
        "geometry_msgs/msg/Twist",
        "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    ),
    (
        "geometry_msgs/msg/TwistStamped",
        "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    ),
    (
        "geometry_msgs/msg/Wrench",
        "RIHS01_018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52",
    ),
    (
        "geometry_msgs/msg/WrenchStamped",
        "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
    ),
    (
        "geometry_msgs/msg/Transform",
        "RIHS01_beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        "RIHS01_9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb",
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
    ),
    (
        "nav_msgs/msg/Odometry",
        "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    ),
    (
        "sensor_msgs/msg/Imu",
        "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    ),
    (
        "sensor_msgs/msg/PointField",
        "RIHS01_5c6a4750728c2bcfbbf7037225b20b02d4429634732146b742dee1726637ef01",
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5",
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42",
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
    ),
    (
        "rosgraph_msgs/msg/Clock",
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    ),
    (
        "rcl_interfaces/msg/Log",
        "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
    ),
];

#[test]
fn standard_types_match_the_installed_rosidl_hashes() {
    let mut wrong = Vec::new();
    for (name, want) in INSTALLED {
        let got = rihs01(name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        if got != *want {
            wrong.push(format!("{name}: got {got}, rosidl {want}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // every built-in type but the two without an installed package has a reference here
    let uncovered: Vec<&str> = schema::builtin_types()
        .filter(|t| !INSTALLED.iter().any(|(n, _)| n == t))
        .collect();
    assert_eq!(
        uncovered,
        [
            "tf2_msgs/msg/TFMessage",
            "slosh_msgs/msg/ProbeHeights",
            "slosh_msgs/msg/InterfaceHeights"
        ]
    );
}

#[test]
fn std_msgs_string_from_an_extra_definition() {
    // ros2-client 0.12.1, src/zenoh_backend/type_hash.rs (`known_type_hash`)
    let extra = vec![("std_msgs/msg/String".to_string(), "string data\n".to_string())];
    assert_eq!(
        rihs01("std_msgs/String", &extra).unwrap(),
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    );
}

/// Types without an installed reference: values locked after `tests/rclpy/test_type_hash.py`
/// found them equal to rosbags' independent `hash_rihs01` over its own Kilted definitions
/// (rosbags 0.11.9) and, for the slosh types, to rosidl's own generator run on msg/msg/*.msg.
/// A change of the .msg files must update them.
#[test]
fn types_without_an_installed_package_are_locked() {
    for (name, want) in [
        (
            "tf2_msgs/msg/TFMessage",
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
        ),
        (
            "slosh_msgs/msg/ProbeHeights",
            "RIHS01_3a408102fe5bfe8e5b38dce9fe5e3528520cc5af3f4f9840bd1b884a5a7ae307",
        ),
        (
            "slosh_msgs/msg/InterfaceHeights",
            "RIHS01_d6a56c34667fb329148385cf8924684942ff38a4e01871296098d6dbc820b9fd",
        ),
    ] {
        assert_eq!(rihs01(name, &[]).unwrap(), want, "{name}");
    }
}

#[test]
fn canonical_json_layout() {
    let d = describe_full_text(
        "builtin_interfaces/msg/Time",
        schema::definition("builtin_interfaces/msg/Time").unwrap(),
    )
    .unwrap();
    assert_eq!(
        d.hashable_json(),
        concat!(
            r#"{"type_description": {"type_name": "builtin_interfaces/msg/Time", "fields": ["#,
            r#"{"name": "sec", "type": {"type_id": 6, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}, "#,
            r#"{"name": "nanosec", "type": {"type_id": 7, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}"#,
            r#"]}, "referenced_type_descriptions": []}"#
        )
    );
    // referenced types: transitive, each once, sorted by name, the root not among them
    let text = schema::full_text("geometry_msgs/msg/PoseStamped", &[]).unwrap();
    let d = describe_full_text("geometry_msgs/msg/PoseStamped", &text).unwrap();
    let names: Vec<&str> = d
        .referenced_type_descriptions
        .iter()
        .map(|t| t.type_name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/Point",
            "geometry_msgs/msg/Pose",
            "geometry_msgs/msg/Quaternion",
            "std_msgs/msg/Header"
        ]
    );
    let mut s = String::new();
    json_string("a\"b\\c\n\u{1}é😀", &mut s);
    assert_eq!(s, r#""a\"b\\c\n\u0001\u00e9\ud83d\ude00""#);
}

fn ft(type_id: u8, capacity: u64, string_capacity: u64, nested: &str) -> FieldType {
    FieldType {
        type_id,
        capacity,
        string_capacity,
        nested_type_name: nested.into(),
    }
}

#[test]
fn field_types_of_every_msg_form() {
    let text = "\
# comment line
uint8 A=1
string B = \"x # not a comment\"
int32 C=-3 # constant with a comment
char c
byte b
bool flag true
float32 f 1.5  # default and comment
string s \"hi\"
string<=8 bs
wstring w
wstring<=3 bw
float64[36] cov
uint8[] data
int16[<=4] few
string<=5[<=3] names
string[2] pair
Other[] others
other_pkg/Thing thing
other_pkg/msg/Thing[<=2] things
float64 x#tight comment
";
    let t = parse_msg("my_pkg/Demo", text).unwrap();
    assert_eq!(t.type_name, "my_pkg/msg/Demo");
    let got: Vec<(&str, FieldType)> = t
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.field_type.clone()))
        .collect();
    use type_id::*;
    let want = vec![
        ("c", ft(UINT8, 0, 0, "")),
        ("b", ft(BYTE, 0, 0, "")),
        ("flag", ft(BOOLEAN, 0, 0, "")),
        ("f", ft(FLOAT, 0, 0, "")),
        ("s", ft(STRING, 0, 0, "")),
        ("bs", ft(BOUNDED_STRING, 0, 8, "")),
        ("w", ft(WSTRING, 0, 0, "")),
        ("bw", ft(BOUNDED_WSTRING, 0, 3, "")),
        ("cov", ft(DOUBLE + ARRAY, 36, 0, "")),
        ("data", ft(UINT8 + UNBOUNDED_SEQUENCE, 0, 0, "")),
        ("few", ft(INT16 + BOUNDED_SEQUENCE, 4, 0, "")),
        ("names", ft(BOUNDED_STRING + BOUNDED_SEQUENCE, 3, 5, "")),
        ("pair", ft(STRING + ARRAY, 2, 0, "")),
        ("others", ft(NESTED_TYPE + UNBOUNDED_SEQUENCE, 0, 0, "my_pkg/msg/Other")),
        ("thing", ft(NESTED_TYPE, 0, 0, "other_pkg/msg/Thing")),
        (
            "things",
            ft(NESTED_TYPE + BOUNDED_SEQUENCE, 2, 0, "other_pkg/msg/Thing"),
        ),
        ("x", ft(DOUBLE, 0, 0, "")),
    ];
    assert_eq!(got, want);
    // FieldType ids of type_description_interfaces/msg/FieldType for the array forms
    assert_eq!(got[8].1.type_id, 59); // FIELD_TYPE_DOUBLE_ARRAY
    assert_eq!(got[9].1.type_id, 147); // FIELD_TYPE_UINT8_UNBOUNDED_SEQUENCE
    assert_eq!(got[11].1.type_id, 117); // FIELD_TYPE_BOUNDED_STRING_BOUNDED_SEQUENCE
    assert_eq!(got[13].1.type_id, 145); // FIELD_TYPE_NESTED_TYPE_UNBOUNDED_SEQUENCE
}

#[test]
fn empty_messages_constants_and_errors() {
    // an empty message (or constants only) gets rosidl's placeholder member
    for text in ["", "# nothing\n", "uint8 A=1\n"] {
        let t = parse_msg("p/msg/Empty", text).unwrap();
        assert_eq!(t.fields.len(), 1);
        assert_eq!(t.fields[0].name, "structure_needs_at_least_one_member");
        assert_eq!(t.fields[0].field_type, ft(type_id::UINT8, 0, 0, ""));
    }
    // default values and constants do not change the hash
    let a = rihs01_of_full_text("p/msg/Q", "float64 x\nfloat64 w\n").unwrap();
    let b = rihs01_of_full_text("p/msg/Q", "float64 x 0\nint32 K=3\nfloat64 w 1 # w\n").unwrap();
    assert_eq!(a, b);
    assert!(a.starts_with(RIHS01_PREFIX) && a.len() == 71);
    // field order and names do
    assert_ne!(a, rihs01_of_full_text("p/msg/Q", "float64 w\nfloat64 x\n").unwrap());
    assert_ne!(a, rihs01_of_full_text("p/msg/Q", "float64 x\nfloat64 v\n").unwrap());
    // a referenced type without a definition, and malformed lines
    assert!(rihs01_of_full_text("p/msg/R", "Missing m\n")
        .unwrap_err()
        .contains("p/msg/Missing"));
    assert!(parse_msg("p/msg/R", "float64\n").is_err());
    assert!(parse_msg("p/msg/R", "float64[x] a\n").is_err());
    assert!(parse_msg("p/msg/R", "int32<=3 a\n").is_err());
    assert!(rihs01("nope_msgs/msg/Nope", &[]).is_err());
}
