//! `cdpr arrange --plate-scale S1,S2,...`: the arrangement study repeated for plates whose
//! anchor points are spread wider (or narrower), against the config's own arrangement.

use crate::cmd::arrange::{header, objective_label, plot_arrangement, study, ArrangeArgs};
use anyhow::Result;
use cdpr_design::arrange::plate_scale::scaled_plate;
use cdpr_design::arrange::search::SearchOptions;
use cdpr_design::arrange::Enumeration;
use cdpr_design::study::{describe, score, IdentifiedScore, ScaleRow, ScalesReport};
use cdpr_model::Robot;
use std::sync::atomic::{AtomicBool, Ordering};

/// `--plate-scale`: the study once per scale, on the scaled plate, against the config's
/// own arrangement on that plate and on the unscaled one.
pub(crate) fn run_scales(
    a: &ArrangeArgs,
    robot: &Robot,
    e: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    scales: &[f64],
    cancel: &AtomicBool,
) -> Result<()> {
    let what = objective_label(a, opts);
    let default = score(robot, opts);
    let mut rows = Vec::new();
    let mut human = Vec::new();
    for &s in scales {
        if cancel.load(Ordering::Relaxed) {
            break;
        }
        let scaled = scaled_plate(robot, s)?;
        let st = match study(
            &scaled,
            e,
            ids,
            opts,
            cancel,
            &format!("plate scale {s}"),
            a.refine,
        ) {
            // Ctrl-C before this scale found anything: report the scales done.
            Err(_) if cancel.load(Ordering::Relaxed) => break,
            r => r?,
        };
        let png = a.out.join(format!("best-arrangement-x{s}.png"));
        plot_arrangement(
            &st.best_robot,
            &png,
            &format!(
                "{}: plate x{s}, best arrangement (id {}), {what}: R_S = {:.1} %",
                robot.name,
                st.best.id,
                100.0 * st.best.ratio
            ),
        )?;
        let row = ScaleRow::new(s, &scaled, e, &st, opts.grid.len(), png.display().to_string());
        let radius = row.anchor_radius_max;
        rows.push(row);
        human.push((s, radius, st));
    }
    let doc = ScalesReport {
        header: header(a, robot, e, ids, opts),
        default: IdentifiedScore {
            id: e.id_of(&robot.arrangement),
            score: default.report(),
        },
        scales: rows,
    };
    std::fs::write(a.out.join("results.json"), serde_json::to_string_pretty(&doc)?)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!(
        "{} of {} arrangements ({:?} set), {} points each, {what}",
        ids.len(),
        e.len(),
        a.set,
        opts.grid.len()
    );
    println!("default (config's arrangement, plate x1): {}", default.brief());
    println!("scale  radius      id   best arrangement                                      config's arrangement on this plate     time");
    for (s, radius, st) in &human {
        println!(
            "{:>5} {:>5.3} m {:>7}   {:<52}  {:<37} {:>6.1} s{}",
            s,
            radius,
            st.best.id,
            st.best_score.brief(),
            st.current.brief(),
            st.secs,
            if st.res.cancelled { " (interrupted)" } else { "" }
        );
    }
    for (s, _, st) in &human {
        println!("  x{s}: {}", describe(e, st.best.id).join(" "));
    }
    println!("wrote {}", a.out.join("results.json").display());
    Ok(())
}
