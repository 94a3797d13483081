//! The tangential-contact option, rolling resistance and the Hooke normal law against
//! LAMMPS (`pair granular ... tangential mindlin ... rolling sds ... damping tsuji`, or
//! `hooke ... damping velocity`, with `fix nve/sphere`), where `lmp` is installed: the
//! same grains from the same state, trajectories and spins compared at 0.5, 1 and 2 ms.
//! The scenes: a grain launched sliding on the floor (the grain-wall law: Coulomb
//! sliding, then rolling) and two grains in an oblique collision without gravity (the
//! grain-grain law: a contact that slides, then sticks), each also with rolling
//! resistance; a grain rolling on the floor against the rolling torque; and a cluster
//! of 18 grains thrown at the floor and at each other under the Hooke law.
//!
//! Splash's `k_t = kappa 3/2 K delta^{1/2}` is LAMMPS's mindlin `k_t a` with
//! `kt = 3/2 kappa k_n` (a = sqrt(R* delta)); its tangential damping `x_t C delta^{1/4}`
//! is LAMMPS's `xgammat` times the Tsuji normal damping. Under the Hooke law the
//! tangential spring `kappa k` is LAMMPS's `linear_history`, and the dashpot of each
//! pairing (its reduced mass's) LAMMPS's `eta` of `damping velocity`. The rolling law's
//! coefficients are LAMMPS's `rolling sds` ones as they stand. What differs by design:
//! the damping velocity (Splash's prediction against LAMMPS's half step, O(dt)), the
//! torque arm (LAMMPS's r - delta/2 against r, delta / 2r < 2e-3 here) and the springs
//! a slide leaves (LAMMPS keeps the damping's share in them; both forces sit on the
//! limit while a contact slides, so the sliding grain is compared with the damping on,
//! the scenes whose contacts stick again after sliding without).

use crate::common::temp_dir;
use glam::DVec3;
use splash::lab::crosscheck::lammps_tsuji_input;
use splash::model::contact::{Hooke, NormalModel, SdsRolling};
use splash::model::friction::FrictionModel;
use splash::model::Params;
use splash::world::World;
use std::fs;
use std::path::Path;
use std::process::Command;

/// Sampling times (s).
const TIMES: [f64; 3] = [5e-4, 1e-3, 2e-3];
/// The step of both codes: small, so that the damping velocities' O(dt) difference
/// is below the tolerances.
const DT: f64 = 5e-8;

#[derive(Clone, Copy)]
struct Grain {
    x: DVec3,
    v: DVec3,
    w: DVec3,
}

/// A grain at `x` moving at `v` without spin.
fn moving(x: DVec3, v: DVec3) -> Grain {
    Grain {
        x,
        v,
        w: DVec3::ZERO,
    }
}

/// One scene both codes run: the grains' start and the contact model.
struct Scene {
    params: Params,
    normal: NormalModel,
    friction: Option<FrictionModel>,
    start: Vec<Grain>,
}

/// Splash's states of the grains at each of [`TIMES`].
fn run_splash(scene: &Scene) -> Vec<Vec<Grain>> {
    let pos = scene.start.iter().map(|g| g.x).collect();
    let vel = scene.start.iter().map(|g| g.v).collect();
    let params = Params {
        dt: DT,
        ..scene.params.clone()
    };
    let mut w = World::new(params, pos, vel).unwrap();
    w.set_normal_model(scene.normal).unwrap();
    w.set_friction(scene.friction).unwrap();
    if scene.friction.is_some() {
        for (id, g) in scene.start.iter().enumerate() {
            w.set_angular_velocity(id, g.w);
        }
    }
    let mut out = Vec::new();
    let mut steps = 0u64;
    for t in TIMES {
        let target = (t / DT).round() as u64;
        w.run(target - steps);
        steps = target;
        out.push(
            (0..w.len())
                .map(|id| Grain {
                    x: w.position(id),
                    v: w.velocity(id),
                    w: w.angular_velocity(id),
                })
                .collect(),
        );
    }
    out
}

/// The scene's contact law in LAMMPS's `pair granular` words, for a grain pair or for
/// a grain and the floor (`wall`).
fn lammps_law(scene: &Scene, wall: bool) -> String {
    let p = &scene.params;
    let f = scene.friction;
    let (kappa, xt, mu) = f.map_or((0.0, 0.0, 0.0), |f| {
        (
            f.tangential_stiffness_ratio,
            f.tangential_damping_ratio,
            f.friction,
        )
    });
    let tangential = |kt: f64| match f {
        Some(_) => format!("{kt:e} {xt:e} {mu:e}"),
        None => "0 0".to_string(),
    };
    let mut law = match scene.normal {
        NormalModel::HertzTsuji => {
            let damp = lammps_tsuji_input(p.alpha());
            let kt = tangential(1.5 * kappa * p.k_n);
            format!("hertz {:e} {damp:e} tangential mindlin {kt}", p.k_n)
        }
        NormalModel::Hooke { stiffness } => {
            let m_j = if wall { f64::INFINITY } else { p.mass };
            let eta = Hooke::new(p, stiffness, m_j).damping;
            let kind = if f.is_some() {
                "linear_history"
            } else {
                "linear_nohistory"
            };
            let kt = tangential(kappa * stiffness);
            format!("hooke {stiffness:e} {eta:.17e} tangential {kind} {kt}")
        }
    };
    if let Some(r) = f.and_then(|f| f.rolling) {
        law += &format!(
            " rolling sds {:e} {:e} {:e}",
            r.stiffness, r.damping, r.friction
        );
    }
    law += match scene.normal {
        NormalModel::HertzTsuji => " damping tsuji",
        NormalModel::Hooke { .. } => " damping velocity",
    };
    law
}

/// LAMMPS's states of the same grains at each of [`TIMES`].
fn run_lammps(dir: &Path, scene: &Scene) -> Vec<Vec<Grain>> {
    let params = &scene.params;
    let r = params.radius;
    let density = params.mass / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let mut inp = format!(
        "units si\natom_style sphere\natom_modify map array\nboundary f f f\ncomm_modify vel yes\n\
         newton off\nregion box block 0 {l:e} 0 {l:e} -0.01 {l:e}\ncreate_box 1 box\n",
        l = params.box_side
    );
    for (k, g) in scene.start.iter().enumerate() {
        let (x, v, w) = (g.x, g.v, g.w);
        inp += &format!(
            "create_atoms 1 single {:.17e} {:.17e} {:.17e}\nset atom {id} diameter {:e} density {density:.17e}\n\
             set atom {id} omega {:.17e} {:.17e} {:.17e}\ngroup g{id} id {id}\n\
             velocity g{id} set {:.17e} {:.17e} {:.17e} sum no units box\n",
            x.x,
            x.y,
            x.z,
            2.0 * r,
            w.x,
            w.y,
            w.z,
            v.x,
            v.y,
            v.z,
            id = k + 1
        );
    }
    inp += &format!(
        "pair_style granular\npair_coeff * * {}\nfix wz all wall/gran granular {} zplane 0.0 NULL\n\
         fix grav all gravity {g:e} vector 0 0 -1\nfix int all nve/sphere\nneighbor {skin:e} bin\n\
         neigh_modify delay 0 every 1 check yes\ntimestep {DT:e}\n",
        lammps_law(scene, false),
        lammps_law(scene, true),
        g = params.gravity.max(1e-300),
        skin = params.skin,
    );
    let mut steps = 0u64;
    for (k, t) in TIMES.iter().enumerate() {
        let target = (t / DT).round() as u64;
        inp += &format!(
            "run {}\nwrite_dump all custom {}/s{k}.txt id x y z vx vy vz omegax omegay omegaz \
             modify sort id format float %.17g\n",
            target - steps,
            dir.display()
        );
        steps = target;
    }
    fs::write(dir.join("in.friction"), inp).unwrap();
    let out = Command::new("lmp")
        .args([
            "-in",
            "in.friction",
            "-log",
            "log.lammps",
            "-screen",
            "none",
        ])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "lmp failed: {}",
        fs::read_to_string(dir.join("log.lammps")).unwrap_or_default()
    );
    (0..TIMES.len())
        .map(|k| {
            let text = fs::read_to_string(dir.join(format!("s{k}.txt"))).unwrap();
            let rows = text
                .lines()
                .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
                .skip(1);
            rows.map(|l| {
                let f: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                Grain {
                    x: DVec3::new(f[1], f[2], f[3]),
                    v: DVec3::new(f[4], f[5], f[6]),
                    w: DVec3::new(f[7], f[8], f[9]),
                }
            })
            .collect()
        })
        .collect()
}

/// The largest differences over the samples: position / r, velocity / `v_scale`,
/// r omega / `v_scale`.
fn worst(a: &[Vec<Grain>], b: &[Vec<Grain>], r: f64, v_scale: f64) -> [f64; 3] {
    let mut m = [0.0_f64; 3];
    for (sa, sb) in a.iter().zip(b) {
        assert_eq!(sa.len(), sb.len());
        for (ga, gb) in sa.iter().zip(sb) {
            m[0] = m[0].max((ga.x - gb.x).length() / r);
            m[1] = m[1].max((ga.v - gb.v).length() / v_scale);
            m[2] = m[2].max(r * (ga.w - gb.w).length() / v_scale);
        }
    }
    m
}

/// Runs `scene` in both codes (LAMMPS in a fresh folder named `name`) and returns the
/// largest differences (see [`worst`]), printed.
fn compare(name: &str, scene: &Scene, v_scale: f64) -> [f64; 3] {
    let dir = temp_dir(name);
    let (s, l) = (run_splash(scene), run_lammps(&dir, scene));
    let d = worst(&s, &l, scene.params.radius, v_scale);
    eprintln!(
        "{name}: position {:.2e} r, velocity {:.2e} V, spin {:.2e} V (V = {v_scale} m/s)",
        d[0], d[1], d[2]
    );
    let _ = fs::remove_dir_all(dir);
    d
}

fn assert_lmp() {
    assert!(
        Command::new("lmp").arg("-h").output().is_ok(),
        "lmp not found (apt-get install lammps)"
    );
}

/// A grain at its static overlap on the floor at `v` with spin `w`.
fn on_the_floor(p: &Params, v: DVec3, w: DVec3) -> Grain {
    let r = p.radius;
    let delta0 = p.grain_wall().static_overlap(p.mass * p.gravity);
    Grain {
        x: DVec3::new(0.1, 0.175, r - delta0),
        v,
        w,
    }
}

/// A grain at 2 m/s hitting a resting one off-centre (the centre line at 30 deg to the
/// velocity), without gravity, so the contact slides, then sticks.
fn oblique_hit(p: &Params) -> Vec<Grain> {
    let r = p.radius;
    let c = DVec3::new(0.175, 0.175, 0.1);
    let (s30, c30) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    let from = c - DVec3::new(2.0 * r * c30 + 1e-5, 2.0 * r * s30, 0.0);
    vec![moving(from, DVec3::X * 2.0), moving(c, DVec3::ZERO)]
}

/// The rolling law of the rolling scenes: mu_roll 0.1, a spring of 1e4 N/m.
fn rolling(damping: f64) -> SdsRolling {
    SdsRolling {
        friction: 0.1,
        stiffness: 1e4,
        damping,
    }
}

#[test]
#[ignore = "needs LAMMPS's lmp (apt-get install lammps); .ci/run runs it"]
fn splash_friction_agrees_with_lammps_when_installed() {
    assert_lmp();
    let model = FrictionModel::with_friction(0.4);
    // A grain at its static overlap on the floor, launched at 1 m/s: it slides for
    // 2/7 v0 / (mu g) = 71 ms, so over the 2 ms compared the floor's friction decelerates
    // and spins it (a 0.14% change of v, 2.8e-3 rad/ms of spin: what is compared).
    let p = Params::default();
    let sliding = Scene {
        params: p.clone(),
        normal: NormalModel::HertzTsuji,
        friction: Some(model),
        start: vec![on_the_floor(&p, DVec3::X, DVec3::ZERO)],
    };
    let [dx, dv, dw] = compare("slide", &sliding, 1.0);
    // The spin after 2 ms is r omega = 5/2 mu g t = 2e-2 v0; 1e-5 v0 is 5e-4 of it
    // (measured: 1.4e-6, LAMMPS's half-step damping velocity one step behind).
    assert!(dx < 1e-5 && dv < 1e-5 && dw < 1e-5, "{dx} {dv} {dw}");
    let p0 = Params {
        gravity: 0.0,
        ..Params::default()
    };
    // Without tangential damping: a slide leaves the same spring in both codes (with
    // it LAMMPS's spring keeps the damping's share, and once the contact sticks again
    // the two differ by design: 4% of V, 9% of the spin here).
    let hit = Scene {
        params: p0.clone(),
        normal: NormalModel::HertzTsuji,
        friction: Some(FrictionModel {
            tangential_damping_ratio: 0.0,
            ..model
        }),
        start: oblique_hit(&p0),
    };
    let [dx, dv, dw] = compare("hit", &hit, 2.0);
    // After the contact the grains fly apart spinning (r omega = 0.37 V); the torque
    // arm (delta / 2r < 2e-3 of the torque) and the normal damping velocities bound the
    // difference: 1e-3 of V (measured: 2.5e-4 V in velocity, 2.1e-4 V in r omega).
    assert!(dx < 1e-3 && dv < 1e-3 && dw < 1e-3, "{dx} {dv} {dw}");
}

#[test]
#[ignore = "needs LAMMPS's lmp (apt-get install lammps); .ci/run runs it"]
fn splash_rolling_resistance_agrees_with_lammps_when_installed() {
    assert_lmp();
    let p = Params::default();
    let r = p.radius;
    let with_rolling = |damping, tangential_damping_ratio| FrictionModel {
        rolling: Some(rolling(damping)),
        tangential_damping_ratio,
        ..FrictionModel::with_friction(0.4)
    };
    // A grain rolling without slip at 0.1 m/s on the floor: the rolling torque sits on
    // its limit mu_roll m g r throughout and decelerates it at 5/7 mu_roll g, 1.4e-3 m/s
    // over the 2 ms (what is compared, with the spin that follows it).
    let v0 = 0.1;
    let rolling_on = Scene {
        params: p.clone(),
        normal: NormalModel::HertzTsuji,
        friction: Some(with_rolling(0.5, 1.0)),
        start: vec![on_the_floor(&p, DVec3::X * v0, DVec3::Y * (v0 / r))],
    };
    let [dx, dv, dw] = compare("roll", &rolling_on, v0);
    // 1e-4 v0 is 1/140 of the deceleration's change of v; the damping velocities'
    // O(dt) difference is what is left (measured 2026-12-24: 1.6e-5 v0 in velocity,
    // 3.9e-5 v0 in r omega).
    assert!(dx < 1e-5 && dv < 1e-4 && dw < 1e-4, "{dx} {dv} {dw}");
    // The sliding grain of the friction scene with rolling resistance: the rolling
    // torque (1/4 of the floor friction's here) slows its spin-up from the start.
    let sliding = Scene {
        start: vec![on_the_floor(&p, DVec3::X, DVec3::ZERO)],
        ..rolling_on
    };
    let [dx, dv, dw] = compare("slide-roll", &sliding, 1.0);
    // As the sliding grain without rolling resistance: 1e-5 v0 (measured 1.3e-6 v0
    // in r omega, of a spin-up the rolling torque cuts by a quarter).
    assert!(dx < 1e-5 && dv < 1e-5 && dw < 1e-5, "{dx} {dv} {dw}");
    // Between grains: the cluster of the Hooke scene under the paper's law with
    // friction and rolling resistance, the dampings off (a slide leaves LAMMPS's
    // springs the damping's share, see the module). (Two spheres alone would not do:
    // the friction spins both alike, and omega_i - omega_j, the rolling, stays zero.)
    let cluster = Scene {
        params: p.clone(),
        normal: NormalModel::HertzTsuji,
        friction: Some(with_rolling(0.0, 0.0)),
        start: cluster(&p),
    };
    let [dx, dv, dw] = compare("cluster-roll", &cluster, 0.5);
    // 1e-3 of V, as the Hooke cluster's (measured 3.0e-4 V in velocity, 5.3e-4 V in
    // r omega; rolling resistance itself changes them by 0.17 V and 0.14 V, below).
    assert!(dx < 1e-3 && dv < 1e-3 && dw < 1e-3, "{dx} {dv} {dw}");
    // What rolling resistance changes in Splash itself: far more than the codes differ.
    let free = Scene {
        friction: Some(FrictionModel {
            rolling: None,
            ..with_rolling(0.0, 0.0)
        }),
        params: p.clone(),
        normal: NormalModel::HertzTsuji,
        start: cluster.start.clone(),
    };
    let [_, ev, ew] = worst(&run_splash(&free), &run_splash(&cluster), r, 0.5);
    eprintln!("cluster, Splash with and without rolling: velocity {ev:.2e} V, spin {ew:.2e} V");
    assert!(ev > 10.0 * dv && ew > 10.0 * dw, "{ev} {ew}");
}

/// 18 grains in two 3 x 3 layers a hair apart (1e-5 m), the lower one a hair above the
/// floor, each thrown at up to 0.5 m/s in a direction of its own (a fixed pattern),
/// downwards on the whole: some 60 contacts open, close and chain in the 2 ms.
fn cluster(p: &Params) -> Vec<Grain> {
    let (r, gap) = (p.radius, 1e-5);
    let pitch = 2.0 * r + gap;
    let mut out = Vec::new();
    for k in 0..18 {
        let (i, j, layer) = (k % 3, (k / 3) % 3, k / 9);
        let x = DVec3::new(
            0.15 + i as f64 * pitch,
            0.15 + j as f64 * pitch,
            r + gap + layer as f64 * pitch,
        );
        let phase = k as f64 * 2.399_963;
        let v = 0.5
            * DVec3::new(
                phase.cos() * 0.6,
                phase.sin() * 0.6,
                -0.8 + 0.1 * (k % 5) as f64,
            );
        out.push(moving(x, v));
    }
    out
}

#[test]
#[ignore = "needs LAMMPS's lmp (apt-get install lammps); .ci/run runs it"]
fn splash_hooke_agrees_with_lammps_when_installed() {
    assert_lmp();
    let p = Params::default();
    let hooke = NormalModel::Hooke { stiffness: 1e6 };
    let frictionless = Scene {
        params: p.clone(),
        normal: hooke,
        friction: None,
        start: cluster(&p),
    };
    let [dx, dv, _] = compare("hooke-cluster", &frictionless, 0.5);
    // A linear law whose dashpot takes the velocity LAMMPS takes half a step later:
    // O(dt / t_c) = 2e-3 of each impulse's damped share, compounded over a few
    // collisions per grain; 1e-3 of V (measured 2026-12-24: 2.6e-4 V).
    assert!(dx < 1e-3 && dv < 1e-3, "{dx} {dv}");
    // The same cluster with friction (the tangential damping off, as the collision's).
    let frictional = Scene {
        friction: Some(FrictionModel {
            tangential_damping_ratio: 0.0,
            ..FrictionModel::with_friction(0.4)
        }),
        ..frictionless
    };
    let [dx, dv, dw] = compare("hooke-cluster-friction", &frictional, 0.5);
    // As without friction (measured 2.7e-4 V in velocity, 6.6e-4 V in r omega).
    assert!(dx < 1e-3 && dv < 1e-3 && dw < 1e-3, "{dx} {dv} {dw}");
}
