//! `hil_wire::geo`: the flat-earth projection both ends of the GPS path use.

use hil_wire::geo::{deg_to_e7, e7_to_deg, wrap_deg, EARTH_RADIUS_M};
use hil_wire::{GeoOrigin, Gps, SensorFrame};

#[test]
fn north_is_plus_x_east_is_minus_y_and_round_trip() {
    let o = GeoOrigin::default();
    let [x, y] = o.to_local_xy(o.lat_deg + 0.001, o.lon_deg + 0.001).unwrap();
    assert!((x - 111.19).abs() < 0.05, "{x}");
    assert!(y < -70.0 && y > -80.0, "{y}");
    let (lat, lon) = o.to_global(x, y);
    assert!((lat - (o.lat_deg + 0.001)).abs() < 1e-12);
    assert!((lon - (o.lon_deg + 0.001)).abs() < 1e-12);
    assert!(o.to_local_xy(f64::NAN, 0.0).is_none());
    assert!(o.to_local_xy(90.5, 0.0).is_none());
    assert!(o.to_local(o.lat_deg, o.lon_deg, f64::INFINITY).is_none());
}

#[test]
fn three_d_round_trip_and_one_degree_of_latitude() {
    let o = GeoOrigin::default();
    for p in [
        [0.0, 0.0, 0.0],
        [1500.0, -2200.0, 120.0],
        [-3.25, 7.5, -1.0],
    ] {
        let (lat, lon, alt) = o.to_geodetic(p);
        let back = o.to_local(lat, lon, alt).unwrap();
        for i in 0..3 {
            assert!((back[i] - p[i]).abs() < 1e-6, "{p:?} -> {back:?}");
        }
    }
    // One degree of latitude is R·π/180 m north.
    let [x, _] = o.to_local_xy(o.lat_deg + 1.0, o.lon_deg).unwrap();
    assert!((x - EARTH_RADIUS_M.to_radians()).abs() < 1e-6);
    // Up is +z: 10 m above home AMSL.
    assert_eq!(o.z_from_amsl(o.alt_amsl_m + 10.0), 10.0);
}

#[test]
fn longitude_wraps_across_the_antimeridian() {
    let o = GeoOrigin {
        lat_deg: 0.0,
        lon_deg: 179.9995,
        alt_amsl_m: 0.0,
    };
    // 0.001° east of the origin is −179.9995°: about 111 m east (−y), not 40 000 km west.
    let [_, y] = o.to_local_xy(0.0, -179.9995).unwrap();
    assert!((y + 111.19).abs() < 0.05, "{y}");
    let (_, lon) = o.to_global(0.0, y);
    assert!((lon + 179.9995).abs() < 1e-9, "{lon}");
    assert_eq!(wrap_deg(190.0), -170.0);
}

#[test]
fn int_degrees_round_and_saturate() {
    assert_eq!(deg_to_e7(47.397742), 473_977_420);
    assert_eq!(deg_to_e7(-0.000_000_05), -1);
    assert_eq!(deg_to_e7(1e6), i32::MAX);
    assert_eq!(deg_to_e7(f64::NAN), 0);
    assert!((e7_to_deg(473_977_420) - 47.397742).abs() < 1e-12);
}

#[test]
fn a_gps_fix_placed_by_the_simulator_reads_back_to_centimetres_at_the_autopilot() {
    // The simulator places a local position with to_geodetic, the wire rounds it (1e-7°,
    // mm), the autopilot maps it back with to_local: the same projection on both ends, so
    // only the wire's resolution remains (1e-7° ≈ 1.1 cm north, ≈ 0.75 cm east here).
    let o = GeoOrigin::default();
    for p in [
        [0.0, 0.0, 0.0],
        [250.0, -40.0, 12.5],
        [-1234.5, 987.6, 80.0],
    ] {
        let (lat, lon, alt) = o.to_geodetic(p);
        let frame = SensorFrame {
            time_usec: 0,
            gps: Some(Gps {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: alt,
                fix_type: 3,
                ..Gps::default()
            }),
            ..SensorFrame::default()
        };
        let g = frame.quantised().unwrap().gps.unwrap();
        let back = o.to_local(g.lat_deg, g.lon_deg, g.alt_amsl_m).unwrap();
        assert!((back[0] - p[0]).abs() < 0.006, "{p:?} {back:?}");
        assert!((back[1] - p[1]).abs() < 0.004, "{p:?} {back:?}");
        assert!((back[2] - p[2]).abs() <= 0.0005 + 1e-9, "{p:?} {back:?}");
    }
}
