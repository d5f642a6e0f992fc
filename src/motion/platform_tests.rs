//! Tests of the platform input path (`super`): roll, sway and pose-only input against the body force, IMU
//! specific force, the mount transform, and bad samples (rejected, clamped or reset).

use super::*;
use crate::config::{HarmonicConfig, MotionConfig};
use crate::motion::{Motion, Prescribed};

fn qy(th: f64) -> [f64; 4] {
    [0.0, (0.5 * th).sin(), 0.0, (0.5 * th).cos()]
}

/// Pure roll of the platform about its origin (a pivot 0.3 m above and 0.54 m right of the
/// tank origin) against the prescribed roll about the same pivot, whose kinematics come
/// from exact differentiation: tilt, ω, α and the Euler and centripetal terms agree.
#[test]
fn roll_about_pivot_gives_tilt_euler_and_centripetal_terms() {
    let (amp_deg, w) = (5.0f64, 1.3);
    let (px, pz) = (0.54, 0.3);
    let a = amp_deg.to_radians();
    let mut pm = PlatformMotion::new(PlatformConfig {
        mount_xyz: [-px, 0.0, -pz],
        cutoff_hz: 50.0,
        ..Default::default()
    });
    let pre = Prescribed {
        cfg: MotionConfig {
            roll: HarmonicConfig {
                amplitude: amp_deg,
                frequency: w,
                phase_deg: 0.0,
            },
            pivot_x: px,
            pivot_z: pz,
            ..Default::default()
        },
    };
    let rate = 1000.0;
    for k in 0..=4000 {
        let t = k as f64 / rate;
        let th = a * (w * t).sin();
        let om = a * w * (w * t).cos();
        assert!(pm
            .push(Sample::Twist {
                t,
                v: [0.0; 3],
                w: [0.0, om, 0.0]
            })
            .is_empty());
        assert!(pm
            .push(Sample::Pose {
                t,
                p: [0.0; 3],
                q: qy(th)
            })
            .is_empty());
    }
    let euler_scale = a * w * w * (px * px + pz * pz).sqrt(); // m/s², largest Euler term
    for &t in &[2.0, 2.7, 3.3, 3.9] {
        let k = pm.kinematics_at(t);
        let e = pre.kinematics(t);
        let th = a * (w * t).sin();
        assert!((k.g[0] - 9.81 * th.sin()).abs() < 1e-9 && (k.g[1] + 9.81 * th.cos()).abs() < 1e-9);
        assert!((k.omega - e.omega).abs() < 1e-9, "{t}");
        // filter lag at 50 Hz for a 0.2 Hz signal and one backward step: < 1 % of α_max
        assert!(
            (k.alpha - e.alpha).abs() < 0.01 * a * w * w,
            "{t}: {} vs {}",
            k.alpha,
            e.alpha
        );
        for &(x, z) in &[(px, pz), (0.0, 0.0), (1.08, 0.0), (px, pz + 0.6)] {
            let (f, fe) = (k.force(x, z, 0.0, 0.0), e.force(x, z, 0.0, 0.0));
            for c in 0..2 {
                assert!(
                    (f[c] - fe[c]).abs() < 0.01 * euler_scale,
                    "t {t} at ({x},{z}): {f:?} vs {fe:?}"
                );
            }
        }
        // at the pivot only gravity is felt
        let f = k.force(px, pz, 0.0, 0.0);
        assert!((f[0] - k.g[0]).abs() < 0.01 * euler_scale && (f[1] - k.g[1]).abs() < 0.01 * euler_scale);
    }
}

/// Pure sway x = A sin ωt: the force is −a_O = +A ω² sin ωt along x.
#[test]
fn sway_gives_minus_origin_acceleration() {
    let (amp, w) = (0.01, 3.62);
    let mut pm = PlatformMotion::new(PlatformConfig {
        cutoff_hz: 50.0,
        ..Default::default()
    });
    let rate = 1000.0;
    for k in 0..=3000 {
        let t = k as f64 / rate;
        pm.push(Sample::Twist {
            t,
            v: [amp * w * (w * t).cos(), 0.0, 0.0],
            w: [0.0; 3],
        });
        assert!(pm
            .push(Sample::Pose {
                t,
                p: [amp * (w * t).sin(), 0.0, 0.0],
                q: [0.0, 0.0, 0.0, 1.0]
            })
            .is_empty());
    }
    for &t in &[1.5, 2.0, 2.5, 2.9] {
        let f = pm.kinematics_at(t).force(0.3, 0.2, 0.0, 0.0);
        let want = amp * w * w * (w * t).sin();
        assert!((f[0] - want).abs() < 0.02 * amp * w * w, "{t}: {} vs {want}", f[0]);
        assert!((f[1] + 9.81).abs() < 1e-9);
    }
}

/// Pose-only input (no twist): velocities from differencing poses give the same sway.
#[test]
fn pose_only_input_is_differentiated() {
    let (amp, w) = (0.01, 3.62);
    let mut pm = PlatformMotion::new(PlatformConfig {
        cutoff_hz: 20.0,
        ..Default::default()
    });
    for k in 0..=3000 {
        let t = k as f64 / 500.0;
        pm.push(Sample::Pose {
            t,
            p: [amp * (w * t).sin(), 0.0, 0.0],
            q: [0.0, 0.0, 0.0, 1.0],
        });
    }
    let t = 5.0;
    let f = pm.kinematics_at(t).force(0.0, 0.0, 0.0, 0.0);
    // backward differences and a 20 Hz filter lag ~ 1/500 + 1/(2π·20) s: 0.04 rad of phase
    assert!(
        (f[0] - amp * w * w * (w * t).sin()).abs() < 0.06 * amp * w * w,
        "{}",
        f[0]
    );
}

/// IMU specific force: at rest it reads +g up; accelerating at 0.5 m/s² along x it reads
/// (0.5, 0, g) and the tank feels −0.5.
#[test]
fn imu_specific_force_gives_acceleration() {
    let mut pm = PlatformMotion::new(PlatformConfig::default());
    for k in 0..100 {
        let t = k as f64 * 0.01;
        pm.push(Sample::Imu { t, f: [0.5, 0.0, 9.81] });
        pm.push(Sample::Pose {
            t,
            p: [0.0; 3],
            q: [0.0, 0.0, 0.0, 1.0],
        });
    }
    let k = pm.kinematics_at(0.95);
    assert!((k.a_o[0] - 0.5).abs() < 1e-12 && k.a_o[1].abs() < 1e-12, "{k:?}");
}

/// A tank mounted athwartships (yaw 90°) is driven by platform roll, not pitch; pitch shows
/// up as out-of-plane gravity.
#[test]
fn mount_transform_selects_the_driving_rotation() {
    let phi = 3f64.to_radians();
    let cfg = PlatformConfig {
        mount_rpy: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        ..Default::default()
    };
    let mut pm = PlatformMotion::new(cfg.clone());
    pm.push(Sample::Pose {
        t: 0.0,
        p: [0.0; 3],
        q: rpy_to_quat([phi, 0.0, 0.0]),
    });
    let k = pm.kinematics_at(0.0);
    assert!((k.g[0].abs() - 9.81 * phi.sin()).abs() < 1e-12 && pm.out_of_plane_at(0.0).gravity < 1e-12);
    let mut pm = PlatformMotion::new(cfg);
    pm.push(Sample::Pose {
        t: 0.0,
        p: [0.0; 3],
        q: rpy_to_quat([0.0, phi, 0.0]),
    });
    let k = pm.kinematics_at(0.0);
    assert!(k.g[0].abs() < 1e-12 && (pm.out_of_plane_at(0.0).gravity - 9.81 * phi.sin()).abs() < 1e-12);
}

#[test]
fn bad_samples_are_rejected_clamped_or_reset() {
    let id = [0.0, 0.0, 0.0, 1.0];
    let mut pm = PlatformMotion::new(PlatformConfig::default());
    assert!(pm
        .push(Sample::Pose {
            t: 10.0,
            p: [0.0; 3],
            q: id
        })
        .is_empty());
    let is = |ev: Vec<Event>, pat: &str| ev.len() == 1 && ev[0].reason().contains(pat);
    assert!(is(
        pm.push(Sample::Pose {
            t: 10.01,
            p: [f64::NAN, 0.0, 0.0],
            q: id
        }),
        "NaN"
    ));
    assert!(is(
        pm.push(Sample::Pose {
            t: 10.01,
            p: [0.0; 3],
            q: [0.0; 4]
        }),
        "zero quaternion"
    ));
    assert!(is(
        pm.push(Sample::Pose {
            t: 10.01,
            p: [0.0; 3],
            q: [0.0, 0.0, 0.0, 2.0]
        }),
        "non-unit"
    ));
    assert!(is(
        pm.push(Sample::Pose {
            t: 10.0,
            p: [0.0; 3],
            q: id
        }),
        "duplicated"
    ));
    assert!(is(
        pm.push(Sample::Pose {
            t: 9.9,
            p: [0.0; 3],
            q: id
        }),
        "behind"
    ));
    assert!(is(
        pm.push(Sample::Twist {
            t: f64::INFINITY,
            v: [0.0; 3],
            w: [0.0; 3]
        }),
        "non-finite"
    ));
    // a 1 m jump in 10 ms through a twist that says 100 m/s: acceleration clamped
    pm.push(Sample::Twist {
        t: 10.01,
        v: [100.0, 0.0, 0.0],
        w: [0.0; 3],
    });
    let ev = pm.push(Sample::Pose {
        t: 10.01,
        p: [1.0, 0.0, 0.0],
        q: id,
    });
    assert!(matches!(&ev[0], Event::Clamped(r) if r.contains("clamped")), "{ev:?}");
    let k = pm.kinematics_at(10.01);
    assert!((k.a_o[0].hypot(k.a_o[1]) - 50.0).abs() < 1e-9, "{k:?}");
    // gap and restart
    assert!(matches!(&pm.push(Sample::Pose { t: 12.0, p: [0.0; 3], q: id })[0], Event::Reset(r) if r.contains("gap")));
    assert!(
        matches!(&pm.push(Sample::Pose { t: 3.0, p: [0.0; 3], q: id })[0], Event::Reset(r) if r.contains("jumped back"))
    );
    let k = pm.kinematics_at(3.0);
    assert!(k.g[1] == -9.81 && k.a_o == [0.0, 0.0] && k.alpha == 0.0);
    assert_eq!(pm.newest_time(), Some(3.0));
}

/// A burst (5 s of poses at 10 kHz, as the soak's) grows the history; once pruned back to the
/// 100 Hz stream its capacity is given back, and what it keeps still interpolates.
#[test]
fn a_drained_history_gives_its_capacity_back() {
    let mut pm = PlatformMotion::new(PlatformConfig::default());
    let id = [0.0, 0.0, 0.0, 1.0];
    let mut t = 0.0;
    for _ in 0..50_000 {
        t += 1e-4;
        pm.push(Sample::Pose { t, p: [0.0; 3], q: id });
    }
    assert!(pm.history.capacity() >= 50_000);
    for _ in 0..300 {
        t += 0.01;
        pm.push(Sample::Pose { t, p: [0.0; 3], q: id });
        pm.prune_before(t - 1.0);
    }
    let (len, cap) = (pm.history.len(), pm.history.capacity());
    assert!(len <= 102 && cap <= 4 * 256, "len {len}, capacity {cap}");
    assert_eq!(pm.oldest_time().map(|o| o <= t - 1.0), Some(true));
    assert_eq!(pm.kinematics_at(t - 0.5).a_o, [0.0, 0.0]);
}
