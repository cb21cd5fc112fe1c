//! # The geofence: the stored FENCE plan as local geometry, and the breach test (pure)
//!
//! Inputs: the FENCE items of the last accepted upload (each one validated by
//! [`MissionItem::validate`], the plan by [`validate_plan`]), the local origin
//! ([`GeoOrigin`]), and per check the vehicle position and home in the local paper frame
//! (x north, y west, z up; m) with the distance limits ([`FenceLimits`]).
//! Output: [`Geofence::check`] → `None` when the vehicle is inside the fence, else the
//! first [`FenceViolation`] found.
//!
//! Semantics:
//! - Zones (MAVLink `MAV_CMD_NAV_FENCE_*`): the vehicle must be outside every exclusion
//!   polygon and circle and, when there are inclusion zones, inside every inclusion zone of
//!   at least one inclusion group (param2; the MAVLink definition of groups). With a single
//!   group, the common case (QGroundControl sends group 0), that is "inside every inclusion
//!   zone". PX4's `Geofence` ignores the group and accepts any one inclusion zone; the two
//!   agree for one inclusion zone. The zone altitudes are not used (as PX4).
//! - Distance limits (PX4's `GF_MAX_HOR_DIST` / `GF_MAX_VER_DIST`): horizontal distance
//!   from home and height above home; 0 disables a limit. They apply without any FENCE
//!   plan (PX4 also checks them then).
//! - A point on a boundary counts as inside the zone (the tests are `<=`).
//!
//! Geometry: vertices are projected with the flat-earth projection of [`GeoOrigin`] (the
//! navigator's and the simulator's); points in polygons by the even–odd crossing rule.
//! [`validate_plan`] checks, over the whole upload, that each polygon's vertices come
//! together, as many as each announces (param1), with one inclusion group, and that the
//! polygon is simple (no two non-adjacent edges meet: MAVLink requires it, and a crossing
//! polygon's inside is not what the operator drew).

use super::item::{mav_mission_result as res, MissionItem};
use crate::commander::command::mav_cmd;
use hil_wire::GeoOrigin;

/// A zone of the fence, local frame (x north, y west), m.
#[derive(Debug, Clone, PartialEq)]
pub enum FenceZone {
    /// A simple polygon.
    Polygon {
        /// Vertices, in order.
        vertices: Vec<[f64; 2]>,
        /// True: stay inside; false: stay outside.
        inclusion: bool,
        /// Inclusion group (0 for exclusions).
        group: u16,
        /// Sequence number of its first item (for messages).
        first_seq: u16,
    },
    /// A circle.
    Circle {
        /// Centre, m.
        centre: [f64; 2],
        /// Radius, m.
        radius_m: f64,
        /// True: stay inside; false: stay outside.
        inclusion: bool,
        /// Inclusion group (0 for exclusions).
        group: u16,
        /// Sequence number of its item.
        first_seq: u16,
    },
}

impl FenceZone {
    fn inclusion(&self) -> bool {
        match self {
            FenceZone::Polygon { inclusion, .. } | FenceZone::Circle { inclusion, .. } => {
                *inclusion
            }
        }
    }

    fn group(&self) -> u16 {
        match self {
            FenceZone::Polygon { group, .. } | FenceZone::Circle { group, .. } => *group,
        }
    }

    fn first_seq(&self) -> u16 {
        match self {
            FenceZone::Polygon { first_seq, .. } | FenceZone::Circle { first_seq, .. } => {
                *first_seq
            }
        }
    }

    /// True when `p` is inside the zone or on its boundary.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            FenceZone::Circle {
                centre, radius_m, ..
            } => (p[0] - centre[0]).hypot(p[1] - centre[1]) <= *radius_m,
            FenceZone::Polygon { vertices, .. } => polygon_contains(vertices, p),
        }
    }
}

/// The distance limits, m (0 or less: no limit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FenceLimits {
    /// `GF_MAX_HOR_DIST`: horizontal distance from home, m.
    pub max_horizontal_m: f64,
    /// `GF_MAX_VER_DIST`: height above home, m.
    pub max_vertical_m: f64,
}

/// Why the vehicle is outside the fence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FenceViolation {
    /// Inside the exclusion zone whose first item is `seq`.
    InsideExclusion {
        /// First item of the zone.
        seq: u16,
    },
    /// Outside the inclusion zones (no group holds the vehicle).
    OutsideInclusion,
    /// Farther than `GF_MAX_HOR_DIST` from home.
    MaxHorizontal {
        /// Distance, m.
        distance_m: f64,
    },
    /// Higher than `GF_MAX_VER_DIST` above home.
    MaxVertical {
        /// Height, m.
        height_m: f64,
    },
}

impl core::fmt::Display for FenceViolation {
    /// Short, for STATUSTEXT (≤ 50 characters with a prefix).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FenceViolation::InsideExclusion { seq } => write!(f, "in exclusion zone {seq}"),
            FenceViolation::OutsideInclusion => write!(f, "outside inclusion zone"),
            FenceViolation::MaxHorizontal { distance_m } => {
                write!(f, "{distance_m:.0} m from home")
            }
            FenceViolation::MaxVertical { height_m } => write!(f, "{height_m:.0} m above home"),
        }
    }
}

/// The fence in the local frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Geofence {
    zones: Vec<FenceZone>,
}

fn polygon_contains(v: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = v.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (v[i], v[j]);
        if on_segment(a, b, p) {
            return true;
        }
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    // Collinear within 1 mm of the line, and between the end points.
    cross(a, b, p).abs() <= 1e-3 * len.max(1e-9)
        && p[0] >= a[0].min(b[0]) - 1e-9
        && p[0] <= a[0].max(b[0]) + 1e-9
        && p[1] >= a[1].min(b[1]) - 1e-9
        && p[1] <= a[1].max(b[1]) + 1e-9
}

/// True if segments ab and cd meet (touching included).
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    on_segment(c, d, a) || on_segment(c, d, b) || on_segment(a, b, c) || on_segment(a, b, d)
}

/// A simple polygon: no repeated vertex, no two non-adjacent edges meeting, some area.
fn is_simple(v: &[[f64; 2]]) -> bool {
    let n = v.len();
    let mut area2 = 0.0;
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        area2 += a[0] * b[1] - b[0] * a[1];
        if (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-3 {
            return false;
        }
    }
    if area2.abs() < 1e-6 {
        return false;
    }
    for i in 0..n {
        for j in (i + 1)..n {
            // Skip adjacent edges (they share a vertex by construction).
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if segments_meet(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]) {
                return false;
            }
        }
    }
    true
}

fn is_polygon(command: u16) -> bool {
    matches!(
        command,
        mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    )
}

fn is_inclusion(command: u16) -> bool {
    matches!(
        command,
        mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | mav_cmd::NAV_FENCE_CIRCLE_INCLUSION
    )
}

/// Walk the plan's zones: `f(first index, items of the zone)`. `Err((seq, result))` when a
/// polygon's vertices do not hang together.
fn for_each_zone(
    items: &[MissionItem],
    mut f: impl FnMut(usize, &[MissionItem]) -> Result<(), (u16, u8)>,
) -> Result<(), (u16, u8)> {
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        if !is_polygon(it.command) {
            f(i, &items[i..=i])?;
            i += 1;
            continue;
        }
        // Validated items carry an integral vertex count ≥ 3.
        let n = it.param1 as usize;
        if i + n > items.len() {
            return Err((i as u16, res::INVALID_PARAM1));
        }
        for (k, v) in items[i..i + n].iter().enumerate() {
            let same = v.command == it.command
                && v.param1 == it.param1
                && (!is_inclusion(it.command) || v.inclusion_group() == it.inclusion_group());
            if !same {
                let result = if v.command == it.command && v.param1 == it.param1 {
                    res::INVALID_PARAM2
                } else {
                    res::INVALID_PARAM1
                };
                return Err(((i + k) as u16, result));
            }
        }
        f(i, &items[i..i + n])?;
        i += n;
    }
    Ok(())
}

/// Check a whole FENCE plan (see the module header); `Err((seq, MAV_MISSION_RESULT))`.
pub fn validate_plan(items: &[MissionItem]) -> Result<(), (u16, u8)> {
    for_each_zone(items, |first, zone| {
        if zone.len() < 3 {
            return Ok(());
        }
        // Check simplicity in a projection centred on the polygon itself.
        let o = GeoOrigin {
            lat_deg: f64::from(zone[0].x) * 1e-7,
            lon_deg: f64::from(zone[0].y) * 1e-7,
            alt_amsl_m: 0.0,
        };
        let v: Option<Vec<[f64; 2]>> = zone.iter().map(|p| o.to_local_xy_e7(p.x, p.y)).collect();
        match v {
            Some(v) if is_simple(&v) => Ok(()),
            _ => Err((first as u16, res::INVALID)),
        }
    })
}

impl Geofence {
    /// No zones (the distance limits still apply).
    pub fn empty() -> Self {
        Self::default()
    }

    /// The fence of a FENCE plan, projected about `origin`. `Err((seq, result))` if the
    /// plan does not validate (a stored plan always does).
    pub fn from_items(items: &[MissionItem], origin: &GeoOrigin) -> Result<Self, (u16, u8)> {
        for it in items {
            it.validate().map_err(|r| (it.seq, r))?;
        }
        validate_plan(items)?;
        let mut zones = Vec::new();
        for_each_zone(items, |first, zone| {
            let it = &zone[0];
            let inclusion = is_inclusion(it.command);
            let group = if inclusion { it.inclusion_group() } else { 0 };
            let first_seq = first as u16;
            let local = |p: &MissionItem| {
                origin
                    .to_local_xy_e7(p.x, p.y)
                    .ok_or((p.seq, res::INVALID_PARAM5_X))
            };
            if is_polygon(it.command) {
                let vertices = zone.iter().map(local).collect::<Result<Vec<_>, _>>()?;
                zones.push(FenceZone::Polygon {
                    vertices,
                    inclusion,
                    group,
                    first_seq,
                });
            } else {
                zones.push(FenceZone::Circle {
                    centre: local(it)?,
                    radius_m: f64::from(it.param1),
                    inclusion,
                    group,
                    first_seq,
                });
            }
            Ok(())
        })?;
        Ok(Self { zones })
    }

    /// The zones.
    pub fn zones(&self) -> &[FenceZone] {
        &self.zones
    }

    /// True without zones.
    pub fn is_empty(&self) -> bool {
        self.zones.is_empty()
    }

    /// Where `position_m` stands against the fence (home `home_m`, both local, m); `None`
    /// inside. Non-finite positions are not judged (`None`): the estimate-loss failsafe
    /// owns that case.
    pub fn check(
        &self,
        position_m: [f64; 3],
        home_m: [f64; 3],
        limits: &FenceLimits,
    ) -> Option<FenceViolation> {
        if !position_m.iter().chain(&home_m).all(|v| v.is_finite()) {
            return None;
        }
        let p = [position_m[0], position_m[1]];
        for z in self.zones.iter().filter(|z| !z.inclusion()) {
            if z.contains(p) {
                return Some(FenceViolation::InsideExclusion { seq: z.first_seq() });
            }
        }
        let mut any_inclusion = false;
        let mut held = false;
        let mut groups_seen: [Option<u16>; 8] = [None; 8];
        for z in self.zones.iter().filter(|z| z.inclusion()) {
            any_inclusion = true;
            let g = z.group();
            // Each group once (a few groups at most in practice; more are checked directly).
            if groups_seen.contains(&Some(g)) {
                continue;
            }
            if let Some(slot) = groups_seen.iter_mut().find(|s| s.is_none()) {
                *slot = Some(g);
            }
            let all_in = self
                .zones
                .iter()
                .filter(|o| o.inclusion() && o.group() == g)
                .all(|o| o.contains(p));
            if all_in {
                held = true;
                break;
            }
        }
        if any_inclusion && !held {
            return Some(FenceViolation::OutsideInclusion);
        }
        let horizontal = (p[0] - home_m[0]).hypot(p[1] - home_m[1]);
        if limits.max_horizontal_m > 0.0 && horizontal > limits.max_horizontal_m {
            return Some(FenceViolation::MaxHorizontal {
                distance_m: horizontal,
            });
        }
        let height = position_m[2] - home_m[2];
        if limits.max_vertical_m > 0.0 && height > limits.max_vertical_m {
            return Some(FenceViolation::MaxVertical { height_m: height });
        }
        None
    }
}
