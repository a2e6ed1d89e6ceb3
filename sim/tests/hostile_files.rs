//! Track and car files that parse but make no sense are refused with the
//! field named; every file of torcs-data still loads (and its tracks close).

use std::path::Path;

use sim::{
    car::{first_non_finite_step, CarParams, CarSpec},
    params::Params,
    track::{torcs_data_dir, MAX_RING_GAP, BUNDLED_TRACKS},
    Track,
};

fn oval() -> &'static str {
    BUNDLED_TRACKS.iter().find(|(n, _)| *n == "opgd-oval").unwrap().1
}

/// The oval with the first `from` replaced by `to`: the error, if any.
fn oval_with(from: &str, to: &str) -> Option<String> {
    let text = oval();
    assert!(text.contains(from), "{from}");
    Track::parse(&text.replacen(from, to, 1), Path::new("hostile.xml")).err().map(|e| e.to_string())
}

#[test]
fn nonsense_track_numbers_are_refused_by_name() {
    let lg = r#"name="lg" unit="m" val="500""#;
    let radius = r#"name="radius" unit="m" val="120""#;
    let arc = r#"name="arc" unit="deg" val="180""#;
    let width = r#"name="width" unit="m" val="12.0""#;
    let side = r#"name="width" unit="m" val="5.0""#;
    let step = r#"name="profil steps length" unit="m" val="10""#;
    let friction = r#"name="friction" val="1.2""#;
    let cases = [
        (lg, "1e30", "`lg`"),
        (lg, "inf", "`lg`"),
        (lg, "nan", "`lg`"),
        (lg, "-5", "`lg`"),
        (lg, "0", "`lg`"),
        (radius, "1e30", "`radius`"),
        (radius, "0", "`radius`"),
        (radius, "5", "half the width"),
        (arc, "0", "`arc`"),
        (arc, "1e30", "`arc`"),
        (width, "1e-30", "`width`"),
        (width, "inf", "`width`"),
        (side, "-1", "`width`"),
        (side, "1e30", "`width`"),
        (step, "-1", "`profil steps length`"),
        (friction, "nan", "`friction`"),
        // A lap cut short: the ring no longer closes.
        (lg, "400", "do not close"),
    ];
    for (field, value, named) in cases {
        let to = field.rsplit_once("val=").map(|(head, _)| format!("{head}val=\"{value}\"")).unwrap();
        let err = oval_with(field, &to).unwrap_or_else(|| panic!("{to} was accepted"));
        assert!(err.contains(named) && err.contains("hostile.xml"), "{to}: {err}");
    }
    assert_eq!(oval_with(lg, r#"name="lg" unit="m" val="500.0""#), None, "the oval itself loads");
}

#[test]
fn every_track_of_torcs_data_loads_and_closes() {
    let tracks = Track::all_in(&torcs_data_dir());
    assert!(tracks.len() >= 30, "torcs-data's tracks (make test installs them): {}", tracks.len());
    for file in tracks {
        let track = Track::from_file(&file).unwrap_or_else(|e| panic!("{e}"));
        let (first, last) = (&track.segments[0], track.segments.last().unwrap());
        let end = last.world(last.length, 0.0);
        let gap = (end[0] - first.start[0]).hypot(end[1] - first.start[1]);
        assert!(gap <= MAX_RING_GAP, "{}: open by {gap} m", file.display());
    }
}

#[test]
fn nonsense_car_numbers_are_refused_by_name() {
    let car = |body: &str| {
        let text = format!(r#"<params name="car" type="template">{body}</params>"#);
        let params = Params::parse(&text, Path::new("."), Path::new("car.xml")).unwrap();
        CarSpec::from_params(&params, &CarSpec::car1_trb1()).err().map(|e| e.to_string())
    };
    let section = |s: &str, name: &str, val: &str| format!(r#"<section name="{s}"><attnum name="{name}" val="{val}"/></section>"#);
    for (s, name, val) in [
        ("Car", "mass", "0"),
        ("Car", "mass", "nan"),
        ("Car", "mass", "1e30"),
        ("Car", "front-rear weight repartition", "1.5"),
        ("Engine", "revs maxi", "inf"),
        ("Front Right Wheel", "rim diameter", "0"),
        ("Front Right Wheel", "dynamic friction", "2"),
        ("Steer", "steer lock", "-1"),
    ] {
        let err = car(&section(s, name, val)).unwrap_or_else(|| panic!("{s}/{name} = {val} was accepted"));
        assert!(err.contains(&format!("`{name}`")) && err.contains(s), "{err}");
    }
    assert_eq!(car(&section("Car", "mass", "1200")), None);
}

#[test]
fn every_car_of_torcs_data_loads() {
    let dir = torcs_data_dir().join("cars");
    let mut loaded = 0;
    for entry in std::fs::read_dir(&dir).expect("torcs-data's cars (make test installs them)").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if entry.path().join(format!("{name}.xml")).is_file() {
            CarSpec::load(&name, &torcs_data_dir()).unwrap_or_else(|e| panic!("{e}"));
            loaded += 1;
        }
    }
    assert!(loaded >= 10, "{loaded} cars");
}

/// Found by the car_load fuzz target: a light car with its centre of
/// gravity 5.35 m up moved more load onto one axle than the car weighs,
/// the tyre forces fed the transfer, and within 26 steps at full throttle
/// the state was NaN. Load transfer is now bounded by the load there is.
#[test]
fn a_tall_light_car_stays_finite_at_full_throttle() {
    let text = r#"<params name="tall" type="template">
      <section name="Car">
        <attnum name="mass" unit="kg" val="600.0"/>
        <attnum name="GC height" unit="m" val="5.35"/>
        <attnum name="front-rear weight repartition" val="0.45"/>
      </section>
      <section name="Engine"><section name="data points">
        <section name="1"><attnum name="rpm" unit="rpm" val="0"/><attnum name="Tq" unit="N.m" val="2000.0"/></section>
        <section name="2"><attnum name="rpm" unit="rpm" val="1000"/><attnum name="Tq" unit="N.m" val="150.6"/></section>
        <section name="3"><attnum name="rpm" unit="rpm" val="2000"/><attnum name="Tq" unit="N.m" val="0.0107"/></section>
      </section></section>
    </params>"#;
    let params = Params::parse(text, Path::new("."), Path::new("tall.xml")).unwrap();
    let spec = CarSpec::from_params(&params, &CarSpec::car1_trb1()).unwrap();
    let track = Track::load("opgd-oval").unwrap();
    if let Some((step, car)) = first_non_finite_step(CarParams::from_spec(&spec), &track, 100) {
        panic!("step {step}: {car:?}");
    }
}
