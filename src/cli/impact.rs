//! `splash impact`: one impact on a bed, its observables printed.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use splash::impact::{self, ImpactOptions, ImpactRun, ImpactSummary, Shortcuts};

use splash::job::ranges;
use splash::lab::memory;
use splash::model::contact::Arithmetic;

use super::{check_flag, check_multirate_flag, refuse, OrBadInput};

/// `splash impact`.
#[derive(clap::Args)]
pub struct ImpactArgs {
    #[arg(long)]
    bed: PathBuf,
    /// Incident speed V_I (m/s), in (0, 100] (as the job files' `speeds_m_s`).
    #[arg(long)]
    speed: f64,
    /// Incident angle theta_I (deg) above the horizontal, in (0, 90] (as `angles_deg`).
    #[arg(long)]
    angle: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reference mode: every grain integrated, fixed step t_c/100 of a 40 m/s
    /// contact, no early stop.
    #[arg(long)]
    reference: bool,
    /// Hard time cap (s), in (0, 10] (as `impact.max_time_s`).
    #[arg(long, default_value_t = 0.2)]
    max_time: f64,
    /// Sleep speed (m/s) of the active set, in (0, 1] (as `impact.sleep_speed_m_s`;
    /// default: the accelerated mode's, 0.05).
    #[arg(long)]
    sleep_speed: Option<f64>,
    /// Steps per contact of the fastest live approach (the adaptive step's
    /// resolution; the accelerated mode's is 40), in [10, 1000] (as
    /// `impact.steps_per_contact`).
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Grain-grain contacts in mixed precision (as `impact.contact_arithmetic =
    /// "mixed"`).
    #[arg(long)]
    mixed_contacts: bool,
    /// Multirate stepping with this slowest class, in [1, 4] (as
    /// `setting[i].multirate_levels`).
    #[arg(long)]
    multirate: Option<u32>,
    /// Hard-case checks: energy budget (relative to E_I), largest overlap over r,
    /// grains tunnelled through the floor or a wall (in --json under "audit").
    #[arg(long)]
    audit: bool,
    /// Worker threads (default: RAYON_NUM_THREADS, else one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// The summary as JSON, with the process's peak resident memory (`peak_rss_bytes`,
    /// null where unavailable) and, with --audit, the checks (`audit`).
    #[arg(long)]
    json: bool,
}

/// Runs `splash impact`.
pub fn impact(args: ImpactArgs) -> Result<ExitCode> {
    check_flags(&args)?;
    let b = super::bed::read_bed(&args.bed)?;
    impact::check_launch_fits(&b.params, args.speed, args.angle)
        .map_err(anyhow::Error::msg)
        .or_bad_input()?;
    let opts = options(&args)?;
    let (s, rebounded, checks) = super::in_pool(args.threads, || {
        let mut run = ImpactRun::new(&b, &opts);
        if args.audit {
            run.enable_audit();
        }
        let rule = run.run_to_end();
        let checks = run.audit().cloned();
        let (record, _frames, cost) = run.finish(rule);
        let s = impact::summarize(&record, &cost, b.params.mass);
        (s, record.rebound.is_some(), checks)
    })?;
    let peak = memory::peak_rss_bytes();
    if args.json {
        let mut v = serde_json::to_value(&s)?;
        if let Some(a) = &checks {
            v["audit"] = serde_json::to_value(a)?;
        }
        v["peak_rss_bytes"] = serde_json::to_value(peak)?;
        super::print_json(&v)?;
    } else {
        print_summary(&s, rebounded);
        println!("peak memory        {}", memory::describe(peak));
        if let Some(a) = &checks {
            println!(
                "audit              energy error {:.2e} E_I, max overlap {:.4} r, {} tunnelled, {} checks",
                a.energy_error_max, a.max_overlap_over_r, a.tunnelled, a.checks
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The flags' ranges, checked before the bed is read.
fn check_flags(args: &ImpactArgs) -> Result<()> {
    super::check_threads("--threads", args.threads)?;
    check_flag("--speed", &ranges::SPEED_M_S, args.speed)?;
    check_flag("--angle", &ranges::ANGLE_DEG, args.angle)?;
    check_flag("--max-time", &ranges::MAX_TIME_S, args.max_time)
}

/// The impact's settings from the flags, each optional one checked.
fn options(args: &ImpactArgs) -> Result<ImpactOptions> {
    let mut opts = ImpactOptions::new(args.speed, args.angle, args.seed);
    opts.max_time = args.max_time;
    opts.bed_name = args.bed.display().to_string();
    if args.reference {
        opts.shortcuts = Shortcuts::reference();
    }
    if let Some(v) = args.sleep_speed {
        check_flag("--sleep-speed", &ranges::SLEEP_SPEED_M_S, v)?;
        opts.shortcuts.sleep_speed = v;
    }
    if let Some(n) = args.steps_per_contact {
        check_flag("--steps-per-contact", &ranges::STEPS_PER_CONTACT, n)?;
        if args.reference {
            return Err(refuse(
                "--steps-per-contact sets the adaptive step; --reference has a fixed one",
            ));
        }
        opts.shortcuts.steps_per_contact = n;
    }
    if args.mixed_contacts {
        if args.reference {
            return Err(refuse(
                "--mixed-contacts is a setting of the accelerated mode; --reference keeps f64",
            ));
        }
        opts.shortcuts.contact_arithmetic = Arithmetic::Mixed;
    }
    if let Some(k) = args.multirate {
        check_multirate_flag(k)?;
        opts.shortcuts.multirate_levels = k;
    }
    Ok(opts)
}

fn print_summary(s: &ImpactSummary, rebounded: bool) {
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into());
    println!(
        "e_R                {} (rebound {})",
        opt(s.e_r),
        if rebounded {
            "crossed z_th"
        } else {
            "trapped: never crossed z_th"
        }
    );
    println!("ejected            {}", s.n_ejected);
    println!("mean theta_E       {} deg", opt(s.theta_e_mean_deg));
    println!("E_E (exact sum)    {:.4e} J", s.e_e);
    println!(
        "E_b                {} J",
        s.e_b
            .map(|v| format!("{v:.4e}"))
            .unwrap_or_else(|| "-".into())
    );
    println!("G1/G2/G3 counts    {:?}", s.group_counts);
    println!(
        "G1/G2/G3 E shares  {:.3} / {:.3} / {:.3}",
        s.group_energy_shares[0], s.group_energy_shares[1], s.group_energy_shares[2]
    );
    println!("z_th               {:.4} m", s.z_th);
    println!(
        "simulated time     {:.4} s ({:?})",
        s.simulated_time, s.stop_rule
    );
    println!("steps              {}", s.steps);
    println!("list builds        {}", s.list_builds);
    println!("wall time          {:.2} s", s.wall_seconds);
    println!("mean active grains {:.0}", s.mean_active_grains);
    println!("grains left scene  {}", s.grains_left);
}
