//! # qgc_plan — QGroundControl `.plan` JSON
//!
//! The file QGroundControl's Plan view saves and opens (see QGC's dev guide, "Plan File
//! Format"):
//!
//! ```text
//! { "fileType": "Plan", "version": 1, "groundStation": "...",
//!   "mission": { "version": 2, "firmwareType": 12, "vehicleType": 2,
//!                "cruiseSpeed": 15, "hoverSpeed": 5,
//!                "plannedHomePosition": [lat, lon, alt_amsl],
//!                "items": [ { "type": "SimpleItem", "autoContinue": true, "command": 22,
//!                             "doJumpId": 1, "frame": 3,
//!                             "params": [p1, p2, p3, p4, lat, lon, alt] }, ... ] },
//!   "geoFence": { "version": 2, "circles": [ { "circle": { "center": [lat, lon],
//!                 "radius": r }, "inclusion": true, "version": 1 } ],
//!                 "polygons": [ { "inclusion": true, "polygon": [[lat, lon], ...],
//!                 "version": 1 } ], "breachReturn": [lat, lon, alt] },
//!   "rallyPoints": { "version": 2, "points": [[lat, lon, alt], ...] } }
//! ```
//!
//! - `params[0..4]` may be `null` (QGC writes NaN, e.g. "keep heading", as null) → NaN.
//!   `params[4..7]` (x/lat, y/lon, z/alt) must be numbers.
//! - Only `SimpleItem`s are supported; a `ComplexItem` (survey, corridor scan, structure scan)
//!   is an error that says so: those are QGC-side generators with no MAVLink meaning until QGC
//!   expands them.
//! - `doJumpId` is written as sequence + 1 (what QGC writes; QGC's own home is its seq 0).
//!   In the file a `DO_JUMP`'s param1 names its target by `doJumpId` (QGC resolves it to a
//!   sequence number on load); in [`Plan`] it is the target's index in `items`. The reader and
//!   writer convert, and a jump to a `doJumpId` that no item has is an error.
//! - `mission.plannedHomePosition` is required by QGroundControl's loader: the writer refuses
//!   a plan without [`Plan::home`]; the reader accepts its absence.
//! - The `current` flag is not part of the format: read as false.
//! - Errors name the JSON path, e.g. `mission.items[2].params[4]`; JSON syntax errors (also
//!   numbers that overflow f64, the only way to spell a non-finite number in JSON) name line and
//!   column.
//!
//! The writer emits keys in alphabetical order with 4-space indentation (as QGC does) and
//! integral values without a fraction, so writing what it read gives byte-identical text.

use serde_json::{Map, Value};

use super::{
    is_global_frame, FenceCircle, FencePolygon, GeoFence, GeoPoint, Plan, PlanError, PlanItem,
    MAV_CMD_DO_JUMP,
};

/// `fileType` of a plan file.
pub const FILE_TYPE: &str = "Plan";
/// Plan file `version` this module reads and writes.
pub const FILE_VERSION: i64 = 1;
/// `mission.version` this module reads and writes.
pub const MISSION_VERSION: i64 = 2;
/// `groundStation` written by this module.
pub const GROUND_STATION: &str = "slung-sitl";

fn field_err(field: &str, message: impl Into<String>) -> PlanError {
    PlanError::Field {
        field: field.to_string(),
        message: message.into(),
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn as_obj<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, PlanError> {
    v.as_object().ok_or_else(|| {
        field_err(
            if path.is_empty() { "$" } else { path },
            format!("expected an object, found {}", type_name(v)),
        )
    })
}

fn as_arr<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, PlanError> {
    v.as_array()
        .ok_or_else(|| field_err(path, format!("expected an array, found {}", type_name(v))))
}

fn required<'a>(m: &'a Map<String, Value>, path: &str, key: &str) -> Result<&'a Value, PlanError> {
    m.get(key)
        .ok_or_else(|| field_err(&join(path, key), "required field is missing"))
}

/// An optional field; `null` counts as absent.
fn optional<'a>(m: &'a Map<String, Value>, key: &str) -> Option<&'a Value> {
    m.get(key).filter(|v| !v.is_null())
}

fn as_num(v: &Value, path: &str) -> Result<f64, PlanError> {
    let x = v
        .as_f64()
        .ok_or_else(|| field_err(path, format!("expected a number, found {}", type_name(v))))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(field_err(path, format!("{x} is not a finite number")))
    }
}

fn as_int(v: &Value, path: &str, min: i64, max: i64) -> Result<i64, PlanError> {
    let x = as_num(v, path)?;
    if x.fract() != 0.0 || x < min as f64 || x > max as f64 {
        return Err(field_err(
            path,
            format!("expected an integer in {min}..={max}, found {v}"),
        ));
    }
    Ok(x as i64)
}

fn as_bool(v: &Value, path: &str) -> Result<bool, PlanError> {
    v.as_bool().ok_or_else(|| {
        field_err(
            path,
            format!("expected true or false, found {}", type_name(v)),
        )
    })
}

fn as_str<'a>(v: &'a Value, path: &str) -> Result<&'a str, PlanError> {
    v.as_str()
        .ok_or_else(|| field_err(path, format!("expected a string, found {}", type_name(v))))
}

fn check_lat(v: f64, path: &str) -> Result<f64, PlanError> {
    if (-90.0..=90.0).contains(&v) {
        Ok(v)
    } else {
        Err(field_err(
            path,
            format!("latitude {v} is outside [-90, 90] degrees"),
        ))
    }
}

fn check_lon(v: f64, path: &str) -> Result<f64, PlanError> {
    if (-180.0..=180.0).contains(&v) {
        Ok(v)
    } else {
        Err(field_err(
            path,
            format!("longitude {v} is outside [-180, 180] degrees"),
        ))
    }
}

fn to_f32(x: f64, path: &str) -> Result<f32, PlanError> {
    let y = x as f32;
    if y.is_finite() {
        Ok(y)
    } else {
        Err(field_err(path, format!("{x} does not fit a float32")))
    }
}

/// `[lat, lon]` or `[lat, lon, alt]` (exactly `n` numbers).
fn lat_lon_arr(v: &Value, path: &str, n: usize) -> Result<Vec<f64>, PlanError> {
    let a = as_arr(v, path)?;
    if a.len() != n {
        return Err(field_err(
            path,
            format!("expected {n} numbers, found {} elements", a.len()),
        ));
    }
    let mut out = Vec::with_capacity(n);
    for (i, e) in a.iter().enumerate() {
        out.push(as_num(e, &format!("{path}[{i}]"))?);
    }
    check_lat(out[0], &format!("{path}[0]"))?;
    check_lon(out[1], &format!("{path}[1]"))?;
    Ok(out)
}

fn geo_point(v: &Value, path: &str) -> Result<GeoPoint, PlanError> {
    let a = lat_lon_arr(v, path, 3)?;
    Ok(GeoPoint {
        lat_deg: a[0],
        lon_deg: a[1],
        alt_m: a[2],
    })
}

/// Read one item and its `doJumpId` (if it has one).
fn read_item(v: &Value, path: &str) -> Result<(PlanItem, Option<i64>), PlanError> {
    let m = as_obj(v, path)?;
    let ty_path = join(path, "type");
    let ty = as_str(required(m, path, "type")?, &ty_path)?;
    match ty {
        "SimpleItem" => {}
        "ComplexItem" => {
            let kind = m
                .get("complexItemType")
                .and_then(Value::as_str)
                .unwrap_or("unknown");
            return Err(field_err(
                &ty_path,
                format!(
                    "ComplexItem (complexItemType `{kind}`) is not supported; only SimpleItem \
                     (expand it in QGroundControl or use waypoints)"
                ),
            ));
        }
        other => {
            return Err(field_err(
                &ty_path,
                format!("unknown item type `{other}`; expected `SimpleItem`"),
            ))
        }
    }
    let command = as_int(
        required(m, path, "command")?,
        &join(path, "command"),
        0,
        65535,
    )? as u16;
    let frame = as_int(required(m, path, "frame")?, &join(path, "frame"), 0, 255)? as u8;
    let autocontinue = as_bool(
        required(m, path, "autoContinue")?,
        &join(path, "autoContinue"),
    )?;
    let do_jump_id = optional(m, "doJumpId")
        .map(|j| as_int(j, &join(path, "doJumpId"), 0, i64::from(u32::MAX)))
        .transpose()?;
    let params_path = join(path, "params");
    let params = as_arr(required(m, path, "params")?, &params_path)?;
    if params.len() != 7 {
        return Err(field_err(
            &params_path,
            format!("expected 7 params, found {}", params.len()),
        ));
    }
    let mut p = [0.0f64; 7];
    for (i, e) in params.iter().enumerate() {
        let pp = format!("{params_path}[{i}]");
        p[i] = if e.is_null() && i < 4 {
            f64::NAN
        } else if e.is_null() {
            return Err(field_err(
                &pp,
                "must be a number (null is only allowed in params[0..4])",
            ));
        } else {
            as_num(e, &pp)?
        };
    }
    if is_global_frame(frame) {
        check_lat(p[4], &format!("{params_path}[4]"))?;
        check_lon(p[5], &format!("{params_path}[5]"))?;
    }
    let mut f = [0.0f32; 4];
    for i in 0..4 {
        f[i] = if p[i].is_nan() {
            f32::NAN
        } else {
            to_f32(p[i], &format!("{params_path}[{i}]"))?
        };
    }
    let item = PlanItem {
        frame,
        command,
        current: false,
        autocontinue,
        param1: f[0],
        param2: f[1],
        param3: f[2],
        param4: f[3],
        x_lat_deg: p[4],
        y_lon_deg: p[5],
        z_m: to_f32(p[6], &format!("{params_path}[6]"))?,
    };
    item.check().map_err(|msg| field_err(path, msg))?;
    Ok((item, do_jump_id))
}

fn read_geofence(v: &Value, path: &str) -> Result<GeoFence, PlanError> {
    let m = as_obj(v, path)?;
    if let Some(ver) = optional(m, "version") {
        let ver = as_int(ver, &join(path, "version"), 0, i64::MAX)?;
        if ver != 2 {
            return Err(field_err(
                &join(path, "version"),
                format!("geoFence version {ver} is not supported; expected 2"),
            ));
        }
    }
    let mut fence = GeoFence::default();
    if let Some(circles) = optional(m, "circles") {
        let cpath = join(path, "circles");
        for (i, c) in as_arr(circles, &cpath)?.iter().enumerate() {
            let ip = format!("{cpath}[{i}]");
            let cm = as_obj(c, &ip)?;
            let inclusion = as_bool(required(cm, &ip, "inclusion")?, &join(&ip, "inclusion"))?;
            let circ_path = join(&ip, "circle");
            let circ = as_obj(required(cm, &ip, "circle")?, &circ_path)?;
            let centre = lat_lon_arr(
                required(circ, &circ_path, "center")?,
                &join(&circ_path, "center"),
                2,
            )?;
            let rpath = join(&circ_path, "radius");
            let radius_m = as_num(required(circ, &circ_path, "radius")?, &rpath)?;
            if radius_m <= 0.0 {
                return Err(field_err(&rpath, format!("radius {radius_m} must be > 0")));
            }
            fence.circles.push(FenceCircle {
                lat_deg: centre[0],
                lon_deg: centre[1],
                radius_m,
                inclusion,
            });
        }
    }
    if let Some(polys) = optional(m, "polygons") {
        let ppath = join(path, "polygons");
        for (i, p) in as_arr(polys, &ppath)?.iter().enumerate() {
            let ip = format!("{ppath}[{i}]");
            let pm = as_obj(p, &ip)?;
            let inclusion = as_bool(required(pm, &ip, "inclusion")?, &join(&ip, "inclusion"))?;
            let vpath = join(&ip, "polygon");
            let verts = as_arr(required(pm, &ip, "polygon")?, &vpath)?;
            if verts.len() < 3 {
                return Err(field_err(
                    &vpath,
                    format!("a polygon needs at least 3 vertices, found {}", verts.len()),
                ));
            }
            let mut vertices = Vec::with_capacity(verts.len());
            for (j, vtx) in verts.iter().enumerate() {
                let ll = lat_lon_arr(vtx, &format!("{vpath}[{j}]"), 2)?;
                vertices.push((ll[0], ll[1]));
            }
            fence.polygons.push(FencePolygon {
                vertices,
                inclusion,
            });
        }
    }
    if let Some(b) = optional(m, "breachReturn") {
        fence.breach_return = Some(geo_point(b, &join(path, "breachReturn"))?);
    }
    Ok(fence)
}

/// Parse QGroundControl `.plan` JSON.
pub fn from_str(text: &str) -> Result<Plan, PlanError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let root: Value = serde_json::from_str(text).map_err(|e| {
        // serde_json's message ends with its own " at line L column C": keep it once.
        let mut message = e.to_string();
        if let Some(i) = message.rfind(" at line ") {
            message.truncate(i);
        }
        PlanError::JsonSyntax {
            line: e.line(),
            column: e.column(),
            message,
        }
    })?;
    let m = as_obj(&root, "")?;
    let ft = as_str(required(m, "", "fileType")?, "fileType")?;
    if ft != FILE_TYPE {
        return Err(field_err(
            "fileType",
            format!("expected \"{FILE_TYPE}\", found \"{ft}\""),
        ));
    }
    let ver = as_int(required(m, "", "version")?, "version", 0, i64::MAX)?;
    if ver != FILE_VERSION {
        return Err(field_err(
            "version",
            format!("plan file version {ver} is not supported; expected {FILE_VERSION}"),
        ));
    }
    if let Some(gs) = optional(m, "groundStation") {
        as_str(gs, "groundStation")?;
    }
    let mission = as_obj(required(m, "", "mission")?, "mission")?;
    let mver = as_int(
        required(mission, "mission", "version")?,
        "mission.version",
        0,
        i64::MAX,
    )?;
    if mver != MISSION_VERSION {
        return Err(field_err(
            "mission.version",
            format!("mission version {mver} is not supported; expected {MISSION_VERSION}"),
        ));
    }
    let mut plan = Plan::default();
    if let Some(v) = optional(mission, "cruiseSpeed") {
        plan.cruise_speed_m_s = as_num(v, "mission.cruiseSpeed")?;
    }
    if let Some(v) = optional(mission, "hoverSpeed") {
        plan.hover_speed_m_s = as_num(v, "mission.hoverSpeed")?;
    }
    if let Some(v) = optional(mission, "firmwareType") {
        plan.firmware_type = as_int(v, "mission.firmwareType", 0, 255)? as u8;
    }
    if let Some(v) = optional(mission, "vehicleType") {
        plan.vehicle_type = as_int(v, "mission.vehicleType", 0, 255)? as u8;
    }
    if let Some(v) = optional(mission, "plannedHomePosition") {
        plan.home = Some(geo_point(v, "mission.plannedHomePosition")?);
    }
    let items = as_arr(required(mission, "mission", "items")?, "mission.items")?;
    plan.items.reserve(items.len());
    let mut jump_ids = Vec::with_capacity(items.len());
    for (i, it) in items.iter().enumerate() {
        let (item, id) = read_item(it, &format!("mission.items[{i}]"))?;
        plan.items.push(item);
        // QGC numbers items from 1 (its home is 0); an item without an id gets that number.
        jump_ids.push(id.unwrap_or(i as i64 + 1));
    }
    // DO_JUMP targets: doJumpId in the file → index in `items`.
    for (i, item) in plan.items.iter_mut().enumerate() {
        if item.command == MAV_CMD_DO_JUMP {
            let want = item.param1;
            let target = jump_ids
                .iter()
                .position(|&id| id as f32 == want)
                .ok_or_else(|| {
                    field_err(
                        &format!("mission.items[{i}].params[0]"),
                        format!("DO_JUMP target doJumpId {want} is not the doJumpId of any item"),
                    )
                })?;
            item.param1 = target as f32;
        }
    }
    if let Some(g) = optional(m, "geoFence") {
        plan.geofence = read_geofence(g, "geoFence")?;
    }
    if let Some(r) = optional(m, "rallyPoints") {
        let rm = as_obj(r, "rallyPoints")?;
        if let Some(pts) = optional(rm, "points") {
            for (i, p) in as_arr(pts, "rallyPoints.points")?.iter().enumerate() {
                plan.rally_points
                    .push(geo_point(p, &format!("rallyPoints.points[{i}]"))?);
            }
        }
    }
    Ok(plan)
}

/// A JSON number for `v`: integral values as integers (QGC style), others shortest-exact.
fn num(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 9.0e15 {
        Value::from(v as i64)
    } else {
        serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
    }
}

/// A JSON number for an f32 param, via its shortest decimal (so 0.1f32 is written 0.1);
/// NaN → null.
fn num32(v: f32) -> Value {
    if v.is_nan() {
        return Value::Null;
    }
    let shortest: f64 = v.to_string().parse().unwrap_or(f64::from(v));
    num(shortest)
}

fn obj(pairs: Vec<(&str, Value)>) -> Value {
    // Keys are given in alphabetical order, so the output is the same whether or not
    // serde_json keeps insertion order.
    let mut m = Map::new();
    for (k, v) in pairs {
        m.insert(k.to_string(), v);
    }
    Value::Object(m)
}

/// Write a plan as QGroundControl `.plan` JSON (4-space indent, trailing newline).
pub fn to_string(plan: &Plan) -> Result<String, PlanError> {
    plan.validate()?;
    let Some(home) = plan.home else {
        return Err(PlanError::Invalid {
            what: "home".into(),
            message: "QGroundControl requires mission.plannedHomePosition: set Plan::home".into(),
        });
    };
    let items: Vec<Value> = plan
        .items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            obj(vec![
                ("autoContinue", Value::Bool(it.autocontinue)),
                ("command", Value::from(it.command)),
                ("doJumpId", Value::from(i as u64 + 1)),
                ("frame", Value::from(it.frame)),
                (
                    "params",
                    Value::Array(vec![
                        if it.command == MAV_CMD_DO_JUMP {
                            // Target index → the target's doJumpId (index + 1).
                            num32(it.param1 + 1.0)
                        } else {
                            num32(it.param1)
                        },
                        num32(it.param2),
                        num32(it.param3),
                        num32(it.param4),
                        num(it.x_lat_deg),
                        num(it.y_lon_deg),
                        num32(it.z_m),
                    ]),
                ),
                ("type", Value::from("SimpleItem")),
            ])
        })
        .collect();
    let mut mission = vec![
        ("cruiseSpeed", num(plan.cruise_speed_m_s)),
        ("firmwareType", Value::from(plan.firmware_type)),
        ("hoverSpeed", num(plan.hover_speed_m_s)),
        ("items", Value::Array(items)),
    ];
    mission.push((
        "plannedHomePosition",
        Value::Array(vec![num(home.lat_deg), num(home.lon_deg), num(home.alt_m)]),
    ));
    mission.push(("vehicleType", Value::from(plan.vehicle_type)));
    mission.push(("version", Value::from(MISSION_VERSION)));

    let circles: Vec<Value> = plan
        .geofence
        .circles
        .iter()
        .map(|c| {
            obj(vec![
                (
                    "circle",
                    obj(vec![
                        ("center", Value::Array(vec![num(c.lat_deg), num(c.lon_deg)])),
                        ("radius", num(c.radius_m)),
                    ]),
                ),
                ("inclusion", Value::Bool(c.inclusion)),
                ("version", Value::from(1)),
            ])
        })
        .collect();
    let polygons: Vec<Value> = plan
        .geofence
        .polygons
        .iter()
        .map(|p| {
            obj(vec![
                ("inclusion", Value::Bool(p.inclusion)),
                (
                    "polygon",
                    Value::Array(
                        p.vertices
                            .iter()
                            .map(|&(la, lo)| Value::Array(vec![num(la), num(lo)]))
                            .collect(),
                    ),
                ),
                ("version", Value::from(1)),
            ])
        })
        .collect();
    let mut fence = Vec::new();
    if let Some(b) = plan.geofence.breach_return {
        fence.push((
            "breachReturn",
            Value::Array(vec![num(b.lat_deg), num(b.lon_deg), num(b.alt_m)]),
        ));
    }
    fence.push(("circles", Value::Array(circles)));
    fence.push(("polygons", Value::Array(polygons)));
    fence.push(("version", Value::from(2)));
    let rally: Vec<Value> = plan
        .rally_points
        .iter()
        .map(|r| Value::Array(vec![num(r.lat_deg), num(r.lon_deg), num(r.alt_m)]))
        .collect();

    let root = obj(vec![
        ("fileType", Value::from(FILE_TYPE)),
        ("geoFence", obj(fence)),
        ("groundStation", Value::from(GROUND_STATION)),
        ("mission", obj(mission)),
        (
            "rallyPoints",
            obj(vec![
                ("points", Value::Array(rally)),
                ("version", Value::from(2)),
            ]),
        ),
        ("version", Value::from(FILE_VERSION)),
    ]);
    let mut buf = Vec::with_capacity(256 + 256 * plan.items.len());
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
    serde::Serialize::serialize(&root, &mut ser).map_err(|e| PlanError::Invalid {
        what: "plan".into(),
        message: e.to_string(),
    })?;
    let mut s = String::from_utf8(buf).map_err(|e| PlanError::Invalid {
        what: "plan".into(),
        message: e.to_string(),
    })?;
    s.push('\n');
    Ok(s)
}
