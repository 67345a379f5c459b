//! The paper's handcrafted oracle-group joiner (section "Experiments"), the F-formation
//! rule of thumb after Barua et al. (2024): a queue is joined behind its tail at the
//! queue's own spacing, facing along it; a conversation in the widest gap of its o-space
//! circle at the members' radius, facing the centre; an audience at the best free spot
//! behind the last row, facing the focal point.
//!
//! It is given the members (a queue in line order) and the topology. An audience's focal
//! point is estimated from the members' facings ([`focal_or_ahead`]) even when the context
//! knows it, as the paper's baseline was not told where the stage is. Free space (obstacles at the robot radius, 0.4 m from people) is
//! a perception check it may use; the scoring rules of [`crate::rules`] are not consulted,
//! so that it stays a baseline they can score.

use std::f64::consts::PI;

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{angle_diff, facing, heading_of, normalize_angle};

use crate::group::{centroid, focal_or_ahead, mean_radius, queue_direction};
use crate::{JoinContext, Topology};

/// The handcrafted joining pose; `None` when no free pose is found.
pub fn handcrafted(ctx: &JoinContext) -> Option<Pose2> {
    if ctx.group.members.is_empty() {
        return None;
    }
    match ctx.group.topology {
        Topology::Queue => handcrafted_queue(ctx),
        Topology::Conversation => handcrafted_conversation(ctx),
        Topology::Audience => handcrafted_audience(ctx),
    }
}

fn handcrafted_queue(ctx: &JoinContext) -> Option<Pose2> {
    let m = &ctx.group.members;
    let tail = m.last()?.position;
    let dir = queue_direction(m)?;
    let spacing = if m.len() >= 2 {
        let total: f64 = m.windows(2).map(|w| (w[0].position - w[1].position).norm()).sum();
        (total / (m.len() - 1) as f64).clamp(0.6, 1.1)
    } else {
        0.8
    };
    let heading = heading_of(&dir)?;
    // Straight behind first; then fan out and shorten or lengthen the step.
    for turn in [0.0f64, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0] {
        for step in [spacing, spacing - 0.2, spacing + 0.2] {
            let back = normalize_angle(heading + PI + turn.to_radians());
            let p = tail + facing(back) * step.clamp(0.55, 1.15);
            if ctx.is_free(&p) {
                return Some(Pose2::new(p.x, p.y, heading));
            }
        }
    }
    None
}

fn handcrafted_conversation(ctx: &JoinContext) -> Option<Pose2> {
    let c = centroid(&ctx.group.positions());
    let radius = mean_radius(&ctx.group.positions()).max(0.45);
    let mut angles: Vec<f64> = ctx.group.members.iter().filter_map(|m| heading_of(&(m.position - c))).collect();
    if angles.is_empty() {
        angles.push(0.0);
    }
    angles.sort_by(f64::total_cmp);
    // Gaps between angular neighbours (circularly), widest first.
    let mut gaps: Vec<(f64, f64)> = (0..angles.len())
        .map(|i| {
            let a = angles[i];
            let b = if i + 1 < angles.len() { angles[i + 1] } else { angles[0] + 2.0 * PI };
            let width = if angles.len() == 1 { 2.0 * PI } else { b - a };
            (width, a + width / 2.0)
        })
        .collect();
    gaps.sort_by(|x, y| y.0.total_cmp(&x.0));
    for (_, mid) in gaps {
        for r in [radius, radius * 1.15, radius * 1.3] {
            let p = c + facing(mid) * r;
            if ctx.is_free(&p) {
                return Some(Pose2::new(p.x, p.y, heading_of(&(c - p))?));
            }
        }
    }
    None
}

fn handcrafted_audience(ctx: &JoinContext) -> Option<Pose2> {
    let c = centroid(&ctx.group.positions());
    let focal = focal_or_ahead(&ctx.group.members)?;
    let polar: Vec<(f64, f64)> = ctx
        .group
        .members
        .iter()
        .filter_map(|m| Some(((m.position - focal).norm(), heading_of(&(m.position - focal))?)))
        .collect();
    let r_last = polar.iter().map(|p| p.0).fold(0.0, f64::max);
    let mean_angle = heading_of(&(c - focal))?;
    let spread = polar.iter().map(|p| angle_diff(p.1, mean_angle).abs()).fold(0.0, f64::max) + 0.3;
    let mut best: Option<(f64, Pose2)> = None;
    for r in [r_last + 0.8, r_last + 0.6, r_last + 1.0] {
        let steps = (spread / 0.02).ceil() as i64;
        for k in -steps..=steps {
            let a = mean_angle + k as f64 * 0.02;
            let p = focal + facing(a) * r;
            let nearest = ctx.group.members.iter().map(|m| (m.position - p).norm()).fold(f64::INFINITY, f64::min);
            if !(0.55..=1.15).contains(&nearest) || !ctx.is_free(&p) {
                continue;
            }
            let cost = angle_diff(a, mean_angle).abs();
            if best.as_ref().is_none_or(|(bc, _)| cost < *bc) {
                best = Some((cost, Pose2::new(p.x, p.y, heading_of(&(focal - p))?)));
            }
        }
        if best.is_some() {
            break;
        }
    }
    best.map(|(_, p)| p)
}
