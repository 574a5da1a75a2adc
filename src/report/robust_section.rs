//! The run report's section "A train that survives race day": the robust optimum beside the
//! nominal one, the trade-off plot and table, the Monte Carlo shares, and the robust realistic
//! train with its parts list and gauge setting. Self-contained: [`RobustSection::to_markdown`]
//! is called from one place in [`run`](super::run).

use std::fmt::Write as _;

use crate::parts::list::PartsList;
use crate::parts::RealisticTrain;
use crate::robust::{output, RobustDesign, RobustGroup, RobustModel, Study};
use crate::sim::Evaluation;

/// What the section shows.
pub struct RobustSection<'a> {
    pub study: &'a Study,
    /// The nominal optimum (the refinement's winner).
    pub nominal: Option<&'a Evaluation>,
    /// The robust model of the study's box (for the corner table).
    pub model: &'a RobustModel,
    /// The trade-off plot, relative to the report (PNG), and its SVG twin.
    pub tradeoff_png: &'a str,
    pub tradeoff_svg: &'a str,
    /// The fastest catalogue train under the robust objective, with its parts list.
    pub realistic: Option<(&'a RealisticTrain, &'a PartsList)>,
}

fn t6(t: Option<f64>) -> String {
    t.map_or_else(|| "-".into(), |t| format!("{t:.6} s"))
}

impl RobustSection<'_> {
    /// The section as markdown, starting with its `##` heading.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        self.intro(&mut s);
        self.optimum(&mut s);
        self.per_group(&mut s);
        self.price(&mut s);
        self.monte_carlo(&mut s);
        self.realistic(&mut s);
        s
    }

    /// The heading and what "robust" means here: the worst case over the uncertainty box.
    fn intro(&self, s: &mut String) {
        let unc = &self.study.robust.uncertainty;
        let _ = writeln!(s, "## A train that survives race day\n");
        let _ = writeln!(
            s,
            "The optimum above sits exactly on the wheel-slip limit and stops exactly at the end \
             of the track: a true pressure a little above the gauge's reading makes it slip or \
             run off, one a little below can leave it short. Here every design is judged by its worst case over \
             the uncertainty box ({}): the gauge is set to P_set and the true pressure is \
             anywhere in [P_set - E, P_set + E], inside Table 2's range. Three corner runs \
             decide every constraint (docs/robust.md proves which): the slow corner (lowest \
             pressure, highest C_r and C_d) must reach the finish and gives the worst finish \
             time, the far corner (highest pressure, lowest C_r and C_d) must stop on the \
             track, the slip corner (highest pressure, highest C_r and C_d, lowest mu_s) must \
             not slip.\n",
            unc.describe()
        );
    }

    /// The robust optimum: its setting and worst case, beside the nominal optimum, and its
    /// corners; or that no design survives the box.
    fn optimum(&self, s: &mut String) {
        let st = self.study;
        let winner = st.robust.winner();
        let Some((w, o)) = winner.and_then(|w| w.optimum.map(|o| (w, o))) else {
            let _ = writeln!(
                s,
                "No design of any material survives this box; the closest misses are in \
                 the table below.\n"
            );
            return;
        };
        let _ = writeln!(
            s,
            "The robust optimum is **{}**, piston **{}**: set the gauge to **{}**. Its \
             worst case over the box is **{}**; at the setting with nominal \
             coefficients it runs {}.\n",
            w.material,
            w.placement,
            output::kpa_psi(o.setting_pa()),
            t6(o.worst_t_finish_s()),
            t6(o.nominal_t_finish_s()),
        );
        let _ = writeln!(s, "{}", self.optimum_table(w, &o).to_markdown());
        let _ = writeln!(s, "Its corners:\n");
        let _ = writeln!(s, "{}", output::corner_table(&o, self.model).to_markdown());
    }

    /// The nominal optimum (when there is one) and the robust optimum `o` of group `w`, side
    /// by side.
    fn optimum_table(&self, w: &RobustGroup, o: &RobustDesign) -> crate::view::Table {
        let st = self.study;
        let mut t = crate::view::Table::new(&[
            "",
            "material, piston",
            "P0 / setting",
            "nominal t_finish",
            "worst case over the box",
            "legal Monte Carlo runs",
        ]);
        if let Some(n) = self.nominal {
            t.row([
                "nominal optimum".to_string(),
                format!("{}, {}", n.design.material, n.design.placement),
                output::kpa_psi(n.design.p0_gauge_pa),
                t6(n.outcome.t_finish_s),
                "not robust".to_string(),
                st.mc_nominal.as_ref().map_or("-".into(), |m| {
                    format!("{:.1} % of {}", 100.0 * m.share, m.draws)
                }),
            ]);
        }
        t.row([
            "robust optimum".to_string(),
            format!("{}, {}", w.material, w.placement),
            output::kpa_psi(o.setting_pa()),
            t6(o.nominal_t_finish_s()),
            t6(o.worst_t_finish_s()),
            st.robust_share_label(),
        ]);
        t
    }

    /// The robust optimum of every material and placement.
    fn per_group(&self, s: &mut String) {
        let _ = writeln!(s, "### Robust optimum per material and placement\n");
        let _ = writeln!(
            s,
            "Worst-case finish time, the nominal finish time at the setting, the nominal \
             optimum of the same group and what robustness costs (worst case minus nominal \
             optimum):\n"
        );
        let _ = writeln!(
            s,
            "{}",
            output::summary_table(&self.study.robust).to_markdown()
        );
    }

    /// The trade-off: the winner re-optimised as the errors grow (when it was studied).
    fn price(&self, s: &mut String) {
        let Some(tr) = &self.study.trade_off else {
            return;
        };
        let _ = writeln!(s, "### The price of robustness\n");
        let _ = writeln!(
            s,
            "{}, piston {}, re-optimised as the gauge error grows from 0 to 3 psi and the \
             C_r error from 0 to 20 % (the other errors as above):\n",
            tr.material, tr.placement
        );
        let _ = writeln!(
            s,
            "![worst-case finish time against the gauge and C_r errors]({})\n\n[SVG]({})\n",
            self.tradeoff_png, self.tradeoff_svg
        );
        let _ = writeln!(s, "{}", output::tradeoff_table(tr).to_markdown());
    }

    /// The Monte Carlo shares of legal runs (when any was drawn).
    fn monte_carlo(&self, s: &mut String) {
        let st = self.study;
        let mut rows = Vec::new();
        if let Some(m) = &st.mc_robust {
            rows.push(("robust winner", m));
        }
        if let Some(m) = &st.mc_nominal {
            rows.push(("nominal optimum", m));
        }
        if rows.is_empty() {
            return;
        }
        let _ = writeln!(s, "### Monte Carlo check\n");
        let _ = writeln!(
            s,
            "{} draws uniform in the box (seed {}), each a run of the sweep kernel. A legal \
             run starts, reaches the finish, stops on the track, does not slip and fits; \
             the nominal optimum's own pressure is taken as its gauge setting.\n",
            rows[0].1.draws, rows[0].1.seed
        );
        let _ = writeln!(s, "{}", output::montecarlo_table(&rows).to_markdown());
    }

    /// The robust realistic train with its gauge setting and parts list, or that there is none.
    fn realistic(&self, s: &mut String) {
        let _ = writeln!(s, "### The robust realistic train\n");
        let Some((t, list)) = self.realistic else {
            let _ = writeln!(
                s,
                "No catalogue train is robust for this box (every combination either \
                 slips, runs off, or misses the finish somewhere in it).\n"
            );
            return;
        };
        let _ = writeln!(
            s,
            "The fastest catalogue train that is robust for the same box: {}, piston {}, \
             tube cut to {:.1} mm. **Set the gauge to {:.1} kPa ({:.2} psi)**{}. Worst \
             case {:.6} s; with nominal coefficients at the setting {:.6} s (stops at \
             {:.6} m).\n",
            t.material,
            t.placement,
            t.tank_length_m * 1e3,
            t.p0_gauge_pa / 1e3,
            t.p0_gauge_pa / crate::robust::PSI_PA,
            t.true_pressure_note(),
            t.objective_t_finish_s(),
            t.t_finish_s(),
            t.evaluation.outcome.x_stop_m,
        );
        let _ = writeln!(s, "{}", list.to_markdown());
    }
}
