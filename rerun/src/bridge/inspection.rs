//! The inspector's products in the recording: the deviation-coloured cloud
//! (beside the scan's points, in the left optical frame) and the verdict as a
//! text log entry (INFO pass, ERROR fail, WARN uncertain) with its figures.

use msgs::convert::point_cloud_from_msg;
use msgs::linematch_msgs::InspectionVerdict;
use msgs::sensor_msgs::PointCloud2;

use super::RerunBridge;
use crate::convert::colour_at;
use crate::rr;
use crate::{paths, NODE};

impl RerunBridge {
    /// `inspection/deviation`: the cloud with its deviation colours.
    pub fn on_deviation(&mut self, msg: PointCloud2) {
        let (cloud, colours) = match point_cloud_from_msg(&msg) {
            Ok(c) => c,
            Err(e) => {
                self.drops.drop(NODE, "malformed deviation cloud", e);
                return;
            }
        };
        let key = self.product_scan(&msg.header.stamp);
        let (index, frames) = self.scan_times(key);
        self.set_time(index, Some(frames), &msg.header.stamp);
        let mut positions = Vec::new();
        let mut colors = Vec::new();
        for (i, p) in cloud.points_m.iter().enumerate() {
            if p.iter().all(|c| c.is_finite()) {
                positions.push(*p);
                let [r, g, b] = colour_at(colours.as_ref(), i);
                colors.push(rr::Color::from_rgb(r, g, b));
            }
        }
        let points = rr::Points3D::new(positions)
            .with_colors(colors)
            .with_radii([rr::Radius::new_ui_points(1.5)]);
        self.log(paths::DEVIATION, &points);
        self.stats.deviations_logged += 1;
    }

    /// `inspection/verdict`: one text log entry.
    pub fn on_verdict(&mut self, v: InspectionVerdict) {
        let (label, level) = match v.verdict {
            InspectionVerdict::PASS => ("PASS", rr::TextLogLevel::INFO),
            InspectionVerdict::FAIL => ("FAIL", rr::TextLogLevel::ERROR),
            InspectionVerdict::UNCERTAIN => ("UNCERTAIN", rr::TextLogLevel::WARN),
            other => {
                self.drops
                    .drop(NODE, "malformed verdict", format!("verdict {other}"));
                return;
            }
        };
        let key = self.product_scan(&v.header.stamp);
        let (index, frames) = self.scan_times(key);
        self.set_time(index, Some(frames), &v.header.stamp);
        let figures: Vec<String> = v
            .metrics
            .iter()
            .map(|m| format!("{} {:.4} {}", m.name, m.value, m.unit))
            .collect();
        let text = format!(
            "{}: {label}: {} ({} defect(s); {})",
            v.scan_id,
            v.summary,
            v.defect_centres.len(),
            figures.join(", ")
        );
        self.log(paths::VERDICT, &rr::TextLog::new(text).with_level(level));
        self.stats.verdicts_logged += 1;
    }
}
