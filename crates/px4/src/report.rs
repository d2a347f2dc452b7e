//! The identification of a PX4 log as a report a person reads: what was
//! found, what is identifiable and why, the estimates with σ, and PX4's own
//! figures beside them. `quadcart identify flight.ulg` prints it.

use std::fmt::{self, Write as _};

use crate::identify::Px4Identification;
use crate::load::TOPICS;

/// The topics the report lists when the log has them: the first nine of
/// those the crate reads (the IMU, the commands, the attitude, PX4's hover
/// estimate and the ESCs).
const REPORTED_TOPICS: &[&str] = TOPICS.split_at(9).0;

impl fmt::Display for Px4Identification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write_log(f)?;
        writeln!(f)?;
        self.write_estimates(f)?;
        writeln!(f)?;
        self.write_px4_figures(f)
    }
}

impl Px4Identification {
    /// The log: version, hardware, vehicle, commands, topics, window and
    /// excitation.
    fn write_log(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let log = &self.log;
        let a = &self.assessment;
        writeln!(f, "PX4 log {}", log.path)?;
        let version = log
            .ulog
            .px4_version()
            .or_else(|| log.ulog.info_text("ver_sw").map(str::to_owned))
            .unwrap_or_else(|| "unknown".to_owned());
        let hardware = log.ulog.info_text("ver_hw").unwrap_or("unknown hardware");
        writeln!(f, "  PX4 {version} on {hardware}")?;
        let autostart = log
            .ulog
            .parameter("SYS_AUTOSTART")
            .map_or_else(|| "absent".to_owned(), |v| format!("{v:.0}"));
        let layout = log
            .geometry
            .layout()
            .map_or("not a standard layout", |frame| frame.name());
        writeln!(
            f,
            "  vehicle: {layout}, {} rotors from {}, SYS_AUTOSTART {autostart}, arm {:.3} m",
            log.geometry.rotors.len(),
            log.geometry.source,
            log.geometry.arm_length()
        )?;
        writeln!(
            f,
            "  commands: {} at {:.1} Hz; IMU {:.1} Hz; motor order (PX4 motor per rotor) {:?}",
            log.commands.source,
            a.command_rate_hz,
            a.imu_rate_hz,
            log.motor_order.map(|j| j + 1)
        )?;
        writeln!(f, "  topics:")?;
        for topic in log
            .topics
            .iter()
            .filter(|t| t.samples > 0 && REPORTED_TOPICS.contains(&t.name.as_str()))
        {
            writeln!(
                f,
                "    {:<26} #{} {:>6} samples {:>7.1} Hz",
                topic.name, topic.multi_id, topic.samples, topic.rate_hz
            )?;
        }
        writeln!(
            f,
            "  airborne window {:.3} to {:.3} s ({} IMU samples, {:.1} s)",
            self.window.0,
            self.window.1,
            self.rows.len(),
            a.airborne
        )?;
        writeln!(
            f,
            "  excitation (RMS angular acceleration, rad/s²): roll {:.2}, pitch {:.2}, yaw {:.2} \
             (noise {:.2}, {:.2}, {:.2})",
            a.excitation[0],
            a.excitation[1],
            a.excitation[2],
            a.excitation_noise[0],
            a.excitation_noise[1],
            a.excitation_noise[2]
        )?;
        Ok(())
    }

    /// The estimates with σ, identifiability and plausibility, and why.
    fn write_estimates(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = &self.assessment;
        writeln!(
            f,
            "{:<22} {:>12} {:>11}  {:<16} plausible",
            "parameter", "estimate", "std", "identifiable"
        )?;
        for (i, ((name, estimate), check)) in self
            .estimates
            .final_estimate
            .iter()
            .zip(&self.checks)
            .enumerate()
        {
            let status = if a.identifiable[i] {
                "yes"
            } else {
                "no (guess kept)"
            };
            writeln!(
                f,
                "{name:<22} {:>12.5} {:>11.2e}  {status:<16} {}",
                estimate.value,
                estimate.std,
                if check.plausible { "yes" } else { "NO" }
            )?;
        }
        writeln!(f)?;
        writeln!(f, "why:")?;
        // One line per reason, naming every parameter it applies to.
        let mut seen: Vec<(bool, &str, Vec<&str>)> = Vec::new();
        for (i, name) in quadcart_estimator::PARAMETER_NAMES.iter().enumerate() {
            let key = (a.identifiable[i], a.reasons[i].as_str());
            match seen.iter_mut().find(|(id, r, _)| (*id, *r) == key) {
                Some((_, _, names)) => names.push(name),
                None => seen.push((key.0, key.1, vec![name])),
            }
        }
        for (identified, reason, names) in seen {
            let verdict = if identified {
                "identified"
            } else {
                "not identifiable"
            };
            writeln!(f, "  {}: {verdict}: {reason}", names.join(", "))?;
        }
        let implausible: Vec<_> = self.checks.iter().filter(|c| !c.plausible).collect();
        if !implausible.is_empty() {
            writeln!(f)?;
            writeln!(f, "implausible:")?;
            for c in implausible {
                writeln!(f, "  {}: {}", c.name, c.reason)?;
            }
        }
        Ok(())
    }

    /// PX4's own figures beside quadcart's: the hover balance, the hover
    /// thrust estimate, the ESC speeds.
    fn write_px4_figures(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (log, a) = (&self.log, &self.assessment);
        writeln!(f, "beside PX4's own figures:")?;
        let ours = self.estimates.final_estimate.max_thrust_over_mass;
        writeln!(
            f,
            "  hover balance (mean specific force / mean Σu²): {:.3} m/s² per rotor \
             ({:.2} m/s² for all {} together)",
            a.hover_balance,
            a.hover_balance * self.vehicle.rotors().len() as f64,
            self.vehicle.rotors().len()
        )?;
        match &self.px4.hover_thrust {
            Some(h) => writeln!(
                f,
                "  hover_thrust_estimate {:.3} (signal {:.3}, THR_MDL_FAC {}): \
                 max_thrust_over_mass {:.3} m/s², quadcart {:.3} ± {:.3} ({:+.1} %)",
                h.hover_thrust,
                h.signal,
                log.commands.thrust_model_factor,
                h.max_thrust_over_mass,
                ours.value,
                ours.std,
                100.0 * (ours.value / h.max_thrust_over_mass - 1.0)
            )?,
            None => writeln!(f, "  no hover_thrust_estimate in the window")?,
        }
        match &self.px4.esc {
            Some(esc) => {
                let mut text = String::new();
                for (j, c) in esc.correlation.iter().enumerate() {
                    let _ = write!(text, " Motor{} {c:.2}", j + 1);
                }
                writeln!(
                    f,
                    "  esc_status RPM vs commands (correlation):{text}: {}",
                    if esc.matches {
                        "the commands match the measured speeds"
                    } else {
                        "the commands do NOT follow the measured speeds (mapping or ESC problem?)"
                    }
                )?;
            }
            None => writeln!(f, "  esc_status: no RPM logged")?,
        }
        Ok(())
    }
}
