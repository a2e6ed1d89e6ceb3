//! Car dynamics after TORCS 1.3.7's simuv2, with car1-trb1's numbers
//! (TORCS-PHYSICS.md gives each formula's source file and line).
//!
//! Kept: the 0.002 s step with semi-implicit Euler; the Pacejka-like tyre with
//! TORCS's skid factor, load sensitivity, camber factor and friction circle;
//! per-wheel spin dynamics with TORCS's rear differential (free, spool or
//! limited slip, the reaction torques' difference included); the torque
//! curve with engine braking, limiter cut and the engine locked to the
//! wheels in gear; the gearbox with its 0.15 s clutch release (requests
//! wait, drive is cut, the engine runs free); drag, wings and ride-height
//! ground effect with a quasi-static heave, each wing's downforce and drag
//! on the axles by its lever arms (car.cpp's pitch moments); quasi-static
//! lateral load transfer by the roll centres; the
//! road's bumps (a surface's `roughness`) loading each wheel's spring and
//! damper, their mean taken back as the body settles; brakes that lock;
//! the steering rate limit and Ackermann; fuel mass and use; rolling
//! resistance and the yaw damping it gives; the road's grade and banking
//! (weight by their cosines, gravity downhill); the body's heave and pitch
//! on each axle's springs and dampers, kicked where an axle crosses a joint
//! of the road's planar profile (its wheels, with TORCS's mass, leaving the
//! road over a crest's) and under the longitudinal load transfer (CG
//! height); barrier collisions with damage.
//! Dropped: the body's roll state (its loads are quasi-static), the wheels'
//! own flight over the bumps; car-to-car SOLID contact (see `session` for
//! the simple contact model).

use std::{f64::consts::PI, ops::RangeInclusive};

use crate::{
    params::{Params, ParamsError},
    track::{wrap_angle, Surface, Track, TrackPos},
};

/// Physics step, s (TORCS `RCM_MAX_DT_SIMU`).
pub const DT: f64 = 0.002;
/// Gravity, m/s^2.
pub(crate) const G: f64 = 9.81;
/// TORCS's default engine-brake coefficient (engine.cpp).
const ENGINE_BRAKE: f64 = 0.33;
/// The cap on the accelerator while the clutch releases after a shift
/// (transmission.cpp).
const RELEASE_ACCEL: f64 = 0.1;
/// How fast the body settles onto the bumps' mean load, s. TORCS's body
/// rides on its springs, so over a stretch its wheels carry what its weight
/// and downforce put on them however the road shakes them; the bumps'
/// spring and damper loads alone are not zero on average (the dampers are
/// stiffer one way, car1-trb1's front in bump and its rear in rebound, and
/// a wheel's load stops at 0), and the simulator, which has no body heave or
/// pitch, takes that mean back over this time. Measured against the SCR
/// robot's telemetry (`tyre_telemetry`, g-track-1 at 120 km/h): without it
/// the front axle carried 0.8 kN more than TORCS's and the rear 0.5 kN
/// less, an understeer deficit that a cornering stiffness of 0.9 of
/// wheel.cpp's had stood in for; with it each wheel's mean load is within
/// 2 % of TORCS's and the slip angles match with wheel.cpp's stiffness.
/// The time itself is not TORCS's (its body settles in a tenth of that):
/// 0.2-1 s all match the loads, and 1 s keeps the launch and the
/// traction-control client closest (RESULTS section 10).
const BODY_SETTLING: f64 = 1.0;

/// A wheel's mass, kg (wheel.cpp's default; car1-trb1 names none).
const WHEEL_MASS: f64 = 20.0;

/// TORCS's damage factor of the SCR car's skill level (`simDammageFactor`).
const SKILL_DAMAGE: f64 = 0.8;

/// Everything the dynamics need to know about a car.
#[derive(Clone, Debug, PartialEq)]
pub struct CarParams {
    /// Dry mass, kg.
    pub mass: f64,
    /// Fuel at the start, litres (= kg, as TORCS counts it).
    pub fuel: f64,
    /// Fuel use factor (`fuel cons factor`).
    pub fuel_cons: f64,
    /// Share of the weight on the front axle.
    pub front_weight: f64,
    /// Centre of gravity height, m.
    pub gc_height: f64,
    /// Yaw inertia, kg m^2.
    pub izz: f64,
    /// Axle x from the CG, m: front, rear.
    pub axle_x: [f64; 2],
    /// Half track width, m: front, rear.
    pub half_track: [f64; 2],
    /// Roll centre height, m: front, rear.
    pub roll_centre: [f64; 2],
    /// Static ride height, m: front, rear.
    pub ride_height: [f64; 2],
    /// Suspension rate at the wheel, N/m.
    pub wheel_rate: f64,
    /// Tyre radius, m: front, rear.
    pub tyre_radius: [f64; 2],
    /// Tyre mu.
    pub tyre_mu: f64,
    /// Pacejka B and C (from `stiffness` and `dynamic friction`), E.
    pub tyre_bce: [f64; 3],
    /// Load factor min, max.
    pub load_factor: [f64; 2],
    /// Operating load per axle wheel, N: front, rear.
    pub op_load: [f64; 2],
    /// Camber factor `1 + 0.05 sin(-camber * 18)`: front, rear.
    pub camber_factor: [f64; 2],
    /// Wheel spin inertia, kg m^2.
    pub wheel_inertia: f64,
    /// Suspension bellcrank (wheel travel to damper travel).
    pub bellcrank: f64,
    /// Dampers as in [`CarSpec::dampers`], N s/m: front, rear.
    pub dampers: [[f64; 4]; 2],
    /// `simSkidFactor` of the skill level (semi-pro: 0.3).
    pub skid_factor: f64,
    /// Engine: tickover, limiter, revs max, rad/s.
    pub revs: [f64; 3],
    /// Engine inertia, kg m^2.
    pub engine_inertia: f64,
    /// Torque curve: (rad/s, N m).
    pub torque_curve: Vec<(f64, f64)>,
    /// Gear ratios, index 0 = reverse, 1..=6.
    pub gear_ratios: [f64; 7],
    /// Gear inertias, same indices.
    pub gear_inertia: [f64; 7],
    /// Gear efficiencies, same indices.
    pub gear_efficiency: [f64; 7],
    /// Final drive ratio.
    pub final_ratio: f64,
    /// The rear differential.
    pub differential: Differential,
    /// Shift time, s.
    pub shift_time: f64,
    /// Drag `0.645 Cx A`, N/(m/s)^2.
    pub drag: f64,
    /// Ground-effect lift coefficients: front, rear.
    pub clift: [f64; 2],
    /// Wing `Kx sin(aoa)` and `Kz sin(aoa)`: front, rear.
    pub wing_x: [f64; 2],
    /// Wing downforce terms: front, rear (negative = down).
    pub wing_z: [f64; 2],
    /// The share of each wing's downforce the front axle carries (the
    /// wing's lever arm about the CG against the axles'): front, rear wing.
    pub wing_front_share: [f64; 2],
    /// Each wing's height (`zpos`), m: its drag's lever arm in pitch.
    pub wing_height: [f64; 2],
    /// Full brake torque per wheel, N m: front, rear.
    pub brake_torque: [f64; 2],
    /// Steering lock, rad.
    pub steer_lock: f64,
    /// Steering rate, rad/s.
    pub steer_rate: f64,
    /// Wheelbase, m.
    pub wheelbase: f64,
    /// Body length and width, m (collisions).
    pub body: [f64; 2],
}

/// What a car's numbers may be (SI), wide enough for every car of
/// torcs-data 1.3.7 and anything like them; outside, the dynamics would
/// divide by zero or run away.
pub mod limits {
    use std::{f64::consts::PI, ops::RangeInclusive};

    pub const MASS: RangeInclusive<f64> = 1.0..=100_000.0;
    pub const FUEL: RangeInclusive<f64> = 0.0..=10_000.0;
    pub const HEIGHT: RangeInclusive<f64> = 0.0..=10.0;
    pub const FRACTION: RangeInclusive<f64> = 0.0..=1.0;
    /// Body, tyre and disk dimensions, m.
    pub const SIZE: RangeInclusive<f64> = 0.01..=50.0;
    /// Positions relative to the centre of gravity, m.
    pub const POSITION: RangeInclusive<f64> = -50.0..=50.0;
    /// Dimensionless factors: Cx, mu, fuel use.
    pub const FACTOR: RangeInclusive<f64> = 0.0..=100.0;
    pub const LIFT: RangeInclusive<f64> = -100.0..=100.0;
    pub const RATIO: RangeInclusive<f64> = 0.01..=100.0;
    /// Gear ratios: reverse is negative, an absent gear 0.
    pub const GEAR_RATIO: RangeInclusive<f64> = -100.0..=100.0;
    pub const REVS_MAX: f64 = 100_000.0;
    /// Engine speeds, rad/s.
    pub const REVS: RangeInclusive<f64> = 1.0..=REVS_MAX;
    /// N m.
    pub const TORQUE: RangeInclusive<f64> = -100_000.0..=100_000.0;
    /// A differential's locking torques, N m (divided by).
    pub const LOCKING_TORQUE: RangeInclusive<f64> = 1.0..=100_000.0;
    /// kg m^2.
    pub const INERTIA: RangeInclusive<f64> = 0.0..=10_000.0;
    pub const TIME: RangeInclusive<f64> = 0.0..=10.0;
    /// m^2.
    pub const AREA: RangeInclusive<f64> = 0.0..=100.0;
    pub const ANGLE: RangeInclusive<f64> = -PI..=PI;
    pub const STIFFNESS: RangeInclusive<f64> = 0.0..=10_000.0;
    /// N/m.
    pub const SPRING: RangeInclusive<f64> = 0.0..=1e9;
    /// N s/m.
    pub const DAMPING: RangeInclusive<f64> = 0.0..=1e8;
    /// Pa.
    pub const PRESSURE: RangeInclusive<f64> = 0.0..=1e10;
    pub const STEER_LOCK: RangeInclusive<f64> = 0.001..=PI / 2.0;
    /// rad/s.
    pub const STEER_RATE: RangeInclusive<f64> = 0.001..=1000.0;
}

/// How the rear differential splits the drive (differential.cpp).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Differential {
    /// TORCS's free differential: besides half the drive, each side gets
    /// half the difference of the tyres' reaction torques, which lets a
    /// wheel that grips less run away from the other.
    Free,
    /// Both wheels locked together.
    Spool,
    /// Free while the spin difference stays within `max_slip` of the sum
    /// (less as the drive torque nears `lock`), the excess moved over and
    /// the drive biased towards the slower wheel; a spool beyond `lock` N m
    /// of drive or `lock_brake` N m of engine braking.
    LimitedSlip { max_slip: f64, lock: f64, lock_brake: f64 },
}

/// A car as its TORCS XML describes it, in SI units: the raw numbers from
/// which [`CarParams`] derives everything the dynamics use.
#[derive(Clone, Debug, PartialEq)]
pub struct CarSpec {
    /// `Car/mass`, kg.
    pub mass: f64,
    /// `Car/initial fuel`, l.
    pub fuel: f64,
    /// `Car/GC height`, m.
    pub gc_height: f64,
    /// `Car/front-rear weight repartition`.
    pub front_weight: f64,
    /// `Car/mass repartition coefficient`.
    pub mass_repartition: f64,
    /// `Car/body length`, `body width`, m.
    pub body: [f64; 2],
    /// `Engine/fuel cons factor`.
    pub fuel_cons: f64,
    /// `Engine/tickover`, `revs limiter`, `revs maxi`, rad/s.
    pub revs: [f64; 3],
    /// `Engine/inertia` (category file), kg m^2.
    pub engine_inertia: f64,
    /// `Engine/data points`: (rad/s, N m).
    pub torque_curve: Vec<(f64, f64)>,
    /// `Gearbox/gears/r,1..6`: ratio, inertia, efficiency.
    pub gears: [[f64; 3]; 7],
    /// `Gearbox/shift time`, s.
    pub shift_time: f64,
    /// `Rear Differential/ratio`.
    pub final_ratio: f64,
    /// `Rear Differential/type` and its limited-slip numbers.
    pub differential: Differential,
    /// `Aerodynamics/Cx`, `front area` (m^2).
    pub cx_area: [f64; 2],
    /// `Aerodynamics/front Clift`, `rear Clift`.
    pub clift: [f64; 2],
    /// Wings: (area m^2, angle rad), front then rear.
    pub wings: [[f64; 2]; 2],
    /// Wings' `xpos` and `zpos`, m, front then rear.
    pub wing_pos: [[f64; 2]; 2],
    /// `Front Axle/xpos`, `Rear Axle/xpos`, m.
    pub axle_xpos: [f64; 2],
    /// Roll centre heights, m: front, rear.
    pub roll_centre: [f64; 2],
    /// Wheel `ypos` magnitude, m: front, rear.
    pub wheel_ypos: [f64; 2],
    /// Tyres: rim diameter, width, height/width ratio (m, m, 1): front, rear.
    pub tyres: [[f64; 3]; 2],
    /// Wheel `ride height`, m: front, rear.
    pub ride_height: [f64; 2],
    /// Wheel `camber`, rad: front, rear.
    pub camber: [f64; 2],
    /// Wheel `mu`, `stiffness`, `dynamic friction`.
    pub tyre: [f64; 3],
    /// Wheel `inertia`, kg m^2.
    pub wheel_inertia: f64,
    /// Suspension `spring` (N/m) and `bellcrank`.
    pub spring: [f64; 2],
    /// Dampers, N s/m: `slow bump`, `slow rebound`, `fast bump`, `fast
    /// rebound`; front (`Front Right Suspension`), rear.
    pub dampers: [[f64; 4]; 2],
    /// `Brake System/front-rear brake repartition`, `max pressure` (Pa).
    pub brake_system: [f64; 2],
    /// Brakes: disk diameter (m), piston area (m^2), mu: front, rear.
    pub brakes: [[f64; 3]; 2],
    /// `Steer/steer lock` (rad), `max steer speed` (rad/s).
    pub steer: [f64; 2],
}

impl CarSpec {
    /// car1-trb1, the SCR car, as torcs-data 1.3.7 ships it (and
    /// categories/trb1.xml for the engine inertia).
    pub fn car1_trb1() -> CarSpec {
        let rpm = 2.0 * PI / 60.0;
        let curve = [
            (0.0, 100.0),
            (1000.0, 160.0),
            (2000.0, 190.0),
            (3000.0, 280.0),
            (4000.0, 350.0),
            (5000.0, 405.0),
            (6000.0, 443.0),
            (7000.0, 465.0),
            (8000.0, 483.0),
            (9000.0, 415.0),
            (10000.0, 360.0),
        ];
        CarSpec {
            mass: 1150.0,
            fuel: 94.0,
            gc_height: 0.25,
            front_weight: 0.52,
            mass_repartition: 0.62,
            body: [4.52, 1.94],
            fuel_cons: 1.19,
            revs: [900.0 * rpm, 9152.0 * rpm, 10000.0 * rpm],
            engine_inertia: 0.2,
            torque_curve: curve.iter().map(|&(r, t)| (r * rpm, t)).collect(),
            gears: [
                [-4.0, 0.0037, 0.957],
                [3.0, 0.003, 0.955],
                [1.9, 0.0037, 0.957],
                [1.4, 0.0048, 0.950],
                [1.1, 0.0064, 0.983],
                [0.9, 0.0107, 0.948],
                [0.77, 0.0150, 0.940],
            ],
            shift_time: 0.15,
            final_ratio: 4.5,
            differential: Differential::LimitedSlip { max_slip: 0.03, lock: 5000.0, lock_brake: 1500.0 },
            cx_area: [0.35, 1.92],
            clift: [0.69, 0.70],
            wings: [[0.25, 6f64.to_radians()], [0.7, 14f64.to_radians()]],
            wing_pos: [[2.20, 0.04], [-2.01, 0.99]],
            axle_xpos: [1.22, -1.42],
            roll_centre: [0.07, 0.09],
            wheel_ypos: [0.84, 0.80],
            tyres: [[18.0 * 0.0254, 0.255, 0.40], [18.0 * 0.0254, 0.330, 0.30]],
            ride_height: [0.09, 0.105],
            camber: [-4f64.to_radians(), -3f64.to_radians()],
            tyre: [1.6, 20.0, 0.8],
            wheel_inertia: 1.22,
            spring: [5500.0 * 0.453_592_37 / 0.0254, 1.1],
            dampers: [[400.0, 300.0, 60.0, 60.0], [300.0, 400.0, 60.0, 60.0]].map(|d| d.map(|v| v * 0.453_592_37 / 0.0254)),
            brake_system: [0.54, 29000e3],
            brakes: [[0.38, 50e-4, 0.4], [0.33, 25e-4, 0.4]],
            steer: [21f64.to_radians(), 360f64.to_radians()],
        }
    }

    /// Reads a TORCS car XML over `base` (values the file lacks keep the
    /// base's: TORCS merges the car over its category the same way). A
    /// number outside what a car can be (see [`limits`]) is refused, named.
    pub fn from_params(params: &Params, base: &CarSpec) -> Result<CarSpec, ParamsError> {
        use limits::*;
        let r = &params.root;
        let num = |path: &str, name: &str, default: f64, range: RangeInclusive<f64>| match r.path(path) {
            Some(s) => Ok(params.num_in(s, path, name, range)?.unwrap_or(default)),
            None => Ok::<_, ParamsError>(default),
        };
        let mut c = base.clone();
        c.mass = num("Car", "mass", c.mass, MASS)?;
        c.fuel = num("Car", "initial fuel", c.fuel, FUEL)?;
        c.gc_height = num("Car", "GC height", c.gc_height, HEIGHT)?;
        c.front_weight = num("Car", "front-rear weight repartition", c.front_weight, FRACTION)?;
        c.mass_repartition = num("Car", "mass repartition coefficient", c.mass_repartition, FRACTION)?;
        c.body = [num("Car", "body length", c.body[0], SIZE)?, num("Car", "body width", c.body[1], SIZE)?];
        c.fuel_cons = num("Engine", "fuel cons factor", c.fuel_cons, FACTOR)?;
        c.revs = [
            num("Engine", "tickover", c.revs[0], REVS)?,
            num("Engine", "revs limiter", c.revs[1], REVS)?,
            num("Engine", "revs maxi", c.revs[2], REVS)?,
        ];
        c.engine_inertia = num("Engine", "inertia", c.engine_inertia, INERTIA)?;
        if let Some(points) = r.path("Engine/data points") {
            let mut curve = Vec::new();
            for p in &points.sections {
                let at = format!("Engine/data points/{}", p.name);
                if let (Some(rpm), Some(tq)) = (params.num_in(p, &at, "rpm", 0.0..=REVS_MAX)?, params.num_in(p, &at, "Tq", TORQUE)?) {
                    curve.push((rpm, tq));
                }
            }
            if curve.len() >= 2 {
                c.torque_curve = curve;
            }
        }
        for (k, name) in ["r", "1", "2", "3", "4", "5", "6"].iter().enumerate() {
            let path = format!("Gearbox/gears/{name}");
            c.gears[k] = [
                num(&path, "ratio", c.gears[k][0], GEAR_RATIO)?,
                num(&path, "inertia", c.gears[k][1], INERTIA)?,
                num(&path, "efficiency", c.gears[k][2], FRACTION)?,
            ];
        }
        c.shift_time = num("Gearbox", "shift time", c.shift_time, TIME)?;
        c.final_ratio = num("Rear Differential", "ratio", c.final_ratio, RATIO)?;
        c.differential = match r.path("Rear Differential").and_then(|d| d.str("type")) {
            None => c.differential,
            Some("FREE") => Differential::Free,
            Some("SPOOL") => Differential::Spool,
            Some("LIMITED SLIP") => {
                // TORCS's defaults where neither the file nor its base has a number.
                let (slip, lock) = match c.differential {
                    Differential::LimitedSlip { max_slip, lock, .. } => (max_slip, lock),
                    _ => (0.03, 3000.0),
                };
                let lock = num("Rear Differential", "locking input torque", lock, LOCKING_TORQUE)?;
                Differential::LimitedSlip {
                    max_slip: num("Rear Differential", "max slip bias", slip, FRACTION)?,
                    lock,
                    lock_brake: num("Rear Differential", "locking brake input torque", lock * 0.33, LOCKING_TORQUE)?,
                }
            }
            // The simulator drives the rear wheels of every car: a front- or
            // four-wheel-drive car (NONE, VISCOUS COUPLER) keeps its base's.
            Some(_) => c.differential,
        };
        c.cx_area = [num("Aerodynamics", "Cx", c.cx_area[0], FACTOR)?, num("Aerodynamics", "front area", c.cx_area[1], AREA)?];
        c.clift = [num("Aerodynamics", "front Clift", c.clift[0], LIFT)?, num("Aerodynamics", "rear Clift", c.clift[1], LIFT)?];
        for (k, wing) in ["Front Wing", "Rear Wing"].iter().enumerate() {
            c.wings[k] = [num(wing, "area", c.wings[k][0], AREA)?, num(wing, "angle", c.wings[k][1], ANGLE)?];
            c.wing_pos[k] = [num(wing, "xpos", c.wing_pos[k][0], POSITION)?, num(wing, "zpos", c.wing_pos[k][1], HEIGHT)?];
        }
        for (k, axle) in ["Front Axle", "Rear Axle"].iter().enumerate() {
            c.axle_xpos[k] = num(axle, "xpos", c.axle_xpos[k], POSITION)?;
            c.roll_centre[k] = num(axle, "roll center height", c.roll_centre[k], POSITION)?;
        }
        for (k, wheel) in ["Front Right Wheel", "Rear Right Wheel"].iter().enumerate() {
            c.wheel_ypos[k] = num(wheel, "ypos", -c.wheel_ypos[k], POSITION)?.abs();
            c.tyres[k] = [
                num(wheel, "rim diameter", c.tyres[k][0], SIZE)?,
                num(wheel, "tire width", c.tyres[k][1], SIZE)?,
                num(wheel, "tire height-width ratio", c.tyres[k][2], RATIO)?,
            ];
            c.ride_height[k] = num(wheel, "ride height", c.ride_height[k], HEIGHT)?;
            c.camber[k] = num(wheel, "camber", c.camber[k], ANGLE)?;
        }
        c.tyre = [
            num("Front Right Wheel", "mu", c.tyre[0], FACTOR)?,
            num("Front Right Wheel", "stiffness", c.tyre[1], STIFFNESS)?,
            num("Front Right Wheel", "dynamic friction", c.tyre[2], FRACTION)?,
        ];
        c.wheel_inertia = num("Front Right Wheel", "inertia", c.wheel_inertia, INERTIA)?;
        for (k, susp) in ["Front Right Suspension", "Rear Right Suspension"].iter().enumerate() {
            let [slow_bump, slow_rebound, fast_bump, fast_rebound] = c.dampers[k];
            let given = |name: &str| r.path(susp).and_then(|x| x.num(name)).is_some();
            let bump = num(susp, "slow bump", slow_bump, DAMPING)?;
            let rebound = num(susp, "slow rebound", slow_rebound, DAMPING)?;
            // TORCS: a fast rate the file leaves out is its slow one.
            let fast_bump = if given("slow bump") { bump } else { fast_bump };
            let fast_rebound = if given("slow rebound") { rebound } else { fast_rebound };
            c.dampers[k] = [
                bump,
                rebound,
                num(susp, "fast bump", fast_bump, DAMPING)?,
                num(susp, "fast rebound", fast_rebound, DAMPING)?,
            ];
        }
        c.spring = [
            num("Front Right Suspension", "spring", c.spring[0], SPRING)?,
            num("Front Right Suspension", "bellcrank", c.spring[1], RATIO)?,
        ];
        c.brake_system = [
            num("Brake System", "front-rear brake repartition", c.brake_system[0], FRACTION)?,
            num("Brake System", "max pressure", c.brake_system[1], PRESSURE)?,
        ];
        for (k, brake) in ["Front Right Brake", "Rear Right Brake"].iter().enumerate() {
            c.brakes[k] = [
                num(brake, "disk diameter", c.brakes[k][0], SIZE)?,
                num(brake, "piston area", c.brakes[k][1], AREA)?,
                num(brake, "mu", c.brakes[k][2], FACTOR)?,
            ];
        }
        c.steer = [num("Steer", "steer lock", c.steer[0], STEER_LOCK)?, num("Steer", "max steer speed", c.steer[1], STEER_RATE)?];
        Ok(c)
    }

    /// Loads `<torcs data>/cars/NAME/NAME.xml` merged over car1-trb1's values.
    pub fn load(name: &str, torcs_data: &std::path::Path) -> Result<CarSpec, crate::params::ParamsError> {
        let path = torcs_data.join("cars").join(name).join(format!("{name}.xml"));
        let params = Params::read(&path)?;
        CarSpec::from_params(&params, &CarSpec::car1_trb1())
    }
}

impl CarParams {
    /// `total` (a mass or a load) split between the front and the rear
    /// axle as the car's weight is.
    fn by_axle(&self, total: f64) -> [f64; 2] {
        [total * self.front_weight, total * (1.0 - self.front_weight)]
    }

    /// car1-trb1, the SCR car, with no TORCS data needed.
    pub fn car1_trb1() -> CarParams {
        CarParams::from_spec(&CarSpec::car1_trb1())
    }

    /// Derives the dynamics' values (TORCS-PHYSICS.md section 7 shows each).
    pub fn from_spec(c: &CarSpec) -> CarParams {
        let g = G;
        let wheelbase = c.axle_xpos[0] - c.axle_xpos[1];
        let [mu, stiffness, dynamic_friction] = c.tyre;
        let pacejka_c = 2.0 - 2.0 / PI * dynamic_friction.asin();
        let camber = |a: f64| 1.0 + 0.05 * (-a * 18.0).sin();
        let wing = |[area, angle]: [f64; 2]| {
            let kx = -1.23 * area;
            (kx * angle.sin(), 4.0 * kx * angle.sin())
        };
        let (fwx, fwz) = wing(c.wings[0]);
        let (rwx, rwz) = wing(c.wings[1]);
        let weight0 = [c.mass * g * c.front_weight / 2.0, c.mass * g * (1.0 - c.front_weight) / 2.0];
        // A wing behind the rear axle loads it by more than its downforce
        // and lifts the front (car.cpp's pitch moments about the CG).
        let front_share = |[xpos, _]: [f64; 2]| (xpos - c.axle_xpos[1]) / wheelbase;
        let [rep, pressure] = c.brake_system;
        let brake = |k: usize, share: f64| {
            let [diam, area, bmu] = c.brakes[k];
            pressure * share * diam / 2.0 * area * bmu
        };
        let (l, w) = (c.body[0], c.body[1]);
        CarParams {
            mass: c.mass,
            fuel: c.fuel,
            fuel_cons: c.fuel_cons,
            front_weight: c.front_weight,
            gc_height: c.gc_height,
            izz: c.mass * (w * w + c.mass_repartition.powi(2) * l * l) / 12.0,
            // The CG sits where the weight repartition puts it.
            axle_x: [wheelbase * (1.0 - c.front_weight), -wheelbase * c.front_weight],
            half_track: c.wheel_ypos,
            roll_centre: c.roll_centre,
            ride_height: c.ride_height,
            wheel_rate: c.spring[0] * c.spring[1] * c.spring[1],
            bellcrank: c.spring[1],
            dampers: c.dampers,
            tyre_radius: c.tyres.map(|[rim, width, ratio]| rim / 2.0 + width * ratio),
            tyre_mu: mu,
            tyre_bce: [stiffness / pacejka_c, pacejka_c, 0.7],
            load_factor: [0.8, 1.6],
            op_load: weight0.map(|w| 1.2 * w),
            camber_factor: c.camber.map(camber),
            wheel_inertia: c.wheel_inertia,
            skid_factor: 0.3,
            revs: c.revs,
            engine_inertia: c.engine_inertia,
            torque_curve: c.torque_curve.clone(),
            gear_ratios: c.gears.map(|g| g[0]),
            gear_inertia: c.gears.map(|g| g[1]),
            gear_efficiency: c.gears.map(|g| g[2]),
            final_ratio: c.final_ratio,
            differential: c.differential,
            shift_time: c.shift_time,
            drag: 0.645 * c.cx_area[0] * c.cx_area[1],
            clift: c.clift,
            wing_x: [fwx, rwx],
            wing_z: [fwz, rwz],
            wing_front_share: c.wing_pos.map(front_share),
            wing_height: c.wing_pos.map(|[_, zpos]| zpos),
            brake_torque: [brake(0, rep), brake(1, 1.0 - rep)],
            steer_lock: c.steer[0],
            steer_rate: c.steer[1],
            wheelbase,
            body: c.body,
        }
    }

    fn max_torque(&self, w: f64) -> f64 {
        let c = &self.torque_curve;
        for pair in c.windows(2) {
            let ((r0, t0), (r1, t1)) = (pair[0], pair[1]);
            if w < r1 {
                return t0 + (t1 - t0) * ((w - r0) / (r1 - r0)).max(0.0);
            }
        }
        c.last().map_or(0.0, |p| p.1)
    }
}

/// The driver's commands, clamped as TORCS's `ctrlCheck` does.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Controls {
    /// Steering, -1..1 (+ left).
    pub steer: f64,
    /// Throttle, 0..1.
    pub accel: f64,
    /// Brake, 0..1.
    pub brake: f64,
    /// Clutch pedal, 0..1 (1 = pressed).
    pub clutch: f64,
    /// Gear, -1..6.
    pub gear: i32,
}

/// The state of one car.
#[derive(Clone, Debug, PartialEq)]
pub struct Car {
    /// Parameters.
    pub params: CarParams,
    /// CG position, world m.
    pub pos: [f64; 2],
    /// Velocity, world m/s.
    pub vel: [f64; 2],
    /// Yaw, rad.
    pub yaw: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Wheel spin rates, rad/s: FL, FR, RL, RR. (TORCS's wheel.cpp also
    /// relaxes them, the mean of this step's and the last; measured here, that
    /// takes the standing start further from TORCS's: 15 % off in speed
    /// during 1-4 s against 8 %, so it is left out.)
    pub spin: [f64; 4],
    /// Engine speed, rad/s.
    pub engine: f64,
    /// Engaged gear.
    pub gear: i32,
    /// Time left in the current shift, s.
    shift_left: f64,
    /// Steering angle of the wheels, rad.
    pub steer_angle: f64,
    /// Fuel, litres.
    pub fuel: f64,
    /// Damage points.
    pub damage: f64,
    /// Where it is on the track.
    pub track_pos: TrackPos,
    /// Tyre forces of the last step (relaxation), wheel frame: (Ft, Fn).
    last_force: [[f64; 2]; 4],
    /// Ride heights of the last step: front, rear.
    ride: [f64; 2],
    /// Longitudinal and lateral tyre force totals of the last step, car frame.
    last_total: [f64; 2],
    /// Lateral tyre force per axle of the last step.
    last_axle_fy: [f64; 2],
    /// Road bump height under each wheel at the last step, m (NaN before
    /// the first): its rate drives the dampers.
    last_bump: [f64; 4],
    /// The load the bumps have added to each wheel on average, N, which
    /// the body takes back by settling (see [`BODY_SETTLING`]).
    bump_bias: [f64; 4],
    /// The body on its springs over the road's vertical curve.
    heave: Heave,
    /// Each axle's wheels over the joints of the road's profile.
    wheels_over_joints: Joints,
    /// What each tyre had at the last step: FL, FR, RL, RR.
    pub wheels: [WheelState; 4],
}

/// The body's heave and pitch on each axle's springs, over the road's
/// vertical curve and under braking and acceleration: TORCS's body rides its
/// springs, so a crest unloads the wheels, and a brake loads the front,
/// with the lag and overshoot of the springs and dampers rather than at once.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Heave {
    /// Each axle's springs compressed beyond the level road's load, m:
    /// front, rear.
    compression: [f64; 2],
    /// How fast, m/s.
    rate: [f64; 2],
}

impl Heave {
    /// One step of a car of mass `m` whose axles carry `level` on a level
    /// road, while the tyres' longitudinal forces pitch `transfer` newtons
    /// of load from the front axle to the rear: the load the springs and
    /// dampers add to each axle. The road's vertical curve comes in as
    /// kicks to `rate` where an axle crosses a joint of its profile
    /// ([`Joints`]). Each axle as a mass on its own springs is TORCS's
    /// rigid body in pitch for car1-trb1 (its pitch inertia,
    /// m (length^2 + height^2) / 12, is 1.04 times m a b).
    fn step(&mut self, p: &CarParams, m: f64, level: [f64; 2], transfer: f64) -> [f64; 2] {
        let b = p.bellcrank;
        let mut load = [0.0; 2];
        let mass = p.by_axle(m);
        for axle in 0..2 {
            let springs = 2.0 * (p.wheel_rate * self.compression[axle] + b * damper_force(&p.dampers[axle], b * self.rate[axle]));
            // The wheels push on the road, never pull.
            load[axle] = springs.max(-level[axle]);
            let pitched = if axle == 0 { -transfer } else { transfer };
            self.rate[axle] += (pitched - load[axle]) / mass[axle] * DT;
            self.compression[axle] += self.rate[axle] * DT;
        }
        load
    }

    /// The body's floor on the road under `axle` (collide.cpp
    /// SimCarCollideZ: a wheel whose ride height is gone): each wheel's
    /// road takes its `rebound` share of the body's speed into it; returns
    /// the damage that does. TORCS's cars take it landing from a jump or
    /// bottoming out in a dip (g-track-3's at 771 m: +19 at 13 km/h down).
    fn bottom_out(&mut self, axle: usize, roads: [&Surface; 2]) -> f64 {
        let mut damage = 0.0;
        for road in roads {
            let into = self.rate[axle];
            if into > 0.0 {
                let taken = into * road.rebound;
                self.rate[axle] -= taken;
                // TORCS counts whole points per wheel and step.
                damage += (road.damage * taken * SKILL_DAMAGE).floor();
            }
        }
        damage
    }

    /// At rest under a steady `road_lift`.
    fn settled(p: &CarParams, m: f64, level: [f64; 2], road_lift: f64) -> Heave {
        let mut compression = [0.0; 2];
        let mass = p.by_axle(m);
        for (axle, c) in compression.iter_mut().enumerate() {
            *c = (mass[axle] * road_lift).max(-level[axle]) / (2.0 * p.wheel_rate);
        }
        Heave { compression, rate: [0.0; 2] }
    }

    /// The body's vertical speed on its springs (they stretching: up), m/s:
    /// its centre of gravity's, each axle weighed by its share of the mass,
    /// so a pitch alone (each axle's mass pushed as hard) does not move it.
    fn body_speed(&self, p: &CarParams) -> f64 {
        let [front, rear] = p.by_axle(1.0);
        -(front * self.rate[0] + rear * self.rate[1])
    }
}

/// The road's profile is TORCS's: planar sub-segments of 2.5-6 m, its grade
/// changing at their joints. Where an axle crosses one the road under it
/// changes its vertical speed at once, by v times the change of grade: the
/// body's springs take that as a kick, and over a crest the wheels, which
/// had the road's old vertical speed, leave the new road and fall back
/// onto it under their springs' load (wheel.cpp's `SIM_WH_ONAIR`: the tyre
/// has no load and no grip until they land). At 165 km/h over e-track-4's
/// crest at 765 m that is a few physics steps at each joint: TORCS's
/// braking wheels turn 20-30 rad/s slower than the others there and its
/// body rises by 3 cm, as the simulator's now do (RESULTS section 19).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Joints {
    /// The sub-segment under each axle at the last step (none before the first).
    under: [Option<usize>; 2],
    /// Each axle's wheels above the road, m.
    gap: [f64; 2],
    /// How fast they rise from it, m/s.
    rising: [f64; 2],
}

impl Default for Joints {
    fn default() -> Joints {
        Joints { under: [None; 2], gap: [0.0; 2], rising: [0.0; 2] }
    }
}

impl Joints {
    /// The joints each axle (at `axle_x` m ahead of the centre of gravity at
    /// `cg`) crossed since the last step, at `v_along` m/s along the road:
    /// their kicks go to the springs.
    fn cross(&mut self, track: &Track, cg: &TrackPos, axle_x: [f64; 2], v_along: f64, heave: &mut Heave) {
        for (axle, &x) in axle_x.iter().enumerate() {
            let under = track.segment_ahead(cg, x);
            let Some(last) = self.under[axle].replace(under) else { continue };
            if last == under {
                continue;
            }
            // The road's vertical speed under the axle, new less old.
            let kick = v_along * (track.segments[under].rise() - track.segments[last].rise());
            heave.rate[axle] += kick;
            if kick < 0.0 {
                self.rising[axle] -= kick;
            }
        }
    }

    /// One step of `axle`'s wheels, pushed down by their share of
    /// `axle_load` (N): whether they are off the road at its end. A road
    /// that falls away slower than they can follow in one step keeps them
    /// on it (wheel.cpp checks where the wheel would be after the step).
    fn fly(&mut self, axle: usize, axle_load: f64) -> bool {
        if self.gap[axle] <= 0.0 && self.rising[axle] <= 0.0 {
            return false;
        }
        self.rising[axle] -= (axle_load.max(0.0) / 2.0 / WHEEL_MASS + G) * DT;
        self.gap[axle] += self.rising[axle] * DT;
        if self.gap[axle] > 0.0 {
            return true;
        }
        self.gap[axle] = 0.0;
        self.rising[axle] = 0.0;
        false
    }
}

/// One tyre at the last physics step, in the units of TORCS's
/// `_reaction`, `_wheelSlipSide` and `_wheelSlipAccel` (to compare with
/// the SCR robot's `SCR_TELEMETRY`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelState {
    /// Load, N.
    pub load: f64,
    /// Sine of the slip angle times the wheel's speed, m/s.
    pub slip_side: f64,
    /// Longitudinal slip times the wheel's speed, m/s.
    pub slip_accel: f64,
}

/// Where a wheel touches the road, looked up once per control tick
/// ([`Car::contacts`]); the physics steps of the tick move on from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// The surface under it.
    pub surface: Surface,
    /// Distance along the segment from its start (TORCS's `lg`), m.
    pub along: f64,
    /// Distance from the right edge of the strip it is on, m.
    pub to_right: f64,
    /// The wheel's world position at the lookup, m.
    pub at: [f64; 2],
    /// The track's direction there, a unit vector (zero on a smooth
    /// surface, where nothing uses it).
    pub dir: [f64; 2],
}

/// TORCS's damper threshold between its slow and fast rates, m/s.
const DAMPER_THRESHOLD: f64 = 0.5;

/// A damper's force at `v` m/s (+ bump), N, from `[slow bump, slow rebound,
/// fast bump, fast rebound]` (susp.cpp damperForce).
fn damper_force(rates: &[f64; 4], v: f64) -> f64 {
    let v = v.clamp(-10.0, 10.0);
    let (slow, fast) = if v < 0.0 { (rates[1], rates[3]) } else { (rates[0], rates[2]) };
    let av = v.abs();
    let f = if av < DAMPER_THRESHOLD { slow * av } else { fast * av + (slow - fast) * DAMPER_THRESHOLD };
    f.copysign(v)
}

/// A spin after `dw` rad/s of braking, which cannot reverse it.
fn brake_spin(w: f64, dw: f64) -> f64 {
    if w > 0.0 {
        (w - dw).max(0.0)
    } else {
        (w + dw).min(0.0)
    }
}

/// One step of the rear axle's spins `w` (TORCS's axis order: right, left)
/// under `drive` N m and the tyres' reaction torques `reaction`, each wheel
/// with `inertia` (differential.cpp SimDifferentialUpdate, brakes apart).
fn differential(kind: Differential, drive: f64, w: [f64; 2], reaction: [f64; 2], inertia: f64) -> [f64; 2] {
    let spool = || {
        let w = w[0] + DT * (drive - reaction[0] - reaction[1]) / (2.0 * inertia);
        [w, w]
    };
    let (mut w0, mut w1) = (w[0], w[1]);
    let common = w0.abs() + w1.abs();
    let mut bias = 0.0;
    match kind {
        Differential::Spool => return spool(),
        Differential::LimitedSlip { lock, lock_brake, .. } if drive > lock || drive < -lock_brake => return spool(),
        Differential::LimitedSlip { max_slip, lock, lock_brake } if common != 0.0 => {
            let (lock, sign) = if drive >= 0.0 { (lock, 1.0) } else { (-lock_brake, -1.0) };
            let allowed = max_slip - drive * max_slip / lock;
            let ratio = (w0 - w1).abs() / common;
            if ratio > allowed {
                let excess = (ratio - allowed) * common / 2.0;
                if w0 > w1 {
                    (w0, w1) = (w0 - excess, w1 + excess);
                    bias = -(ratio - allowed) * sign;
                } else {
                    (w0, w1) = (w0 + excess, w1 - excess);
                    bias = (ratio - allowed) * sign;
                }
            }
        }
        _ => {}
    }
    let (t0, t1) = if common != 0.0 {
        let spider = reaction[1] - reaction[0];
        ((drive * (1.0 + bias) + spider) / 2.0, (drive * (1.0 - bias) - spider) / 2.0)
    } else {
        (drive / 2.0, drive / 2.0)
    };
    [w0 + DT * (t0 - reaction[0]) / inertia, w1 + DT * (t1 - reaction[1]) / inertia]
}

/// Wheel order used inside the model.
const FL: usize = 0;
const FR: usize = 1;
const RL: usize = 2;
const RR: usize = 3;

impl Car {
    /// A car at rest at a world pose.
    pub fn new(params: CarParams, track: &Track, pos: [f64; 2], yaw: f64) -> Car {
        // One walk from the start line finds any grid slot.
        Car::at_rest(params, pos, yaw, track.locate(pos, track.segment_at(0.0)))
    }

    /// A car at rest at a world pose already located on the track.
    fn at_rest(params: CarParams, pos: [f64; 2], yaw: f64, track_pos: TrackPos) -> Car {
        Car {
            fuel: params.fuel,
            engine: params.revs[0],
            ride: params.ride_height,
            params,
            pos,
            vel: [0.0; 2],
            yaw,
            yaw_rate: 0.0,
            spin: [0.0; 4],
            gear: 0,
            shift_left: 0.0,
            steer_angle: 0.0,
            damage: 0.0,
            track_pos,
            last_force: [[0.0; 2]; 4],
            last_total: [0.0; 2],
            last_axle_fy: [0.0; 2],
            last_bump: [f64::NAN; 4],
            bump_bias: [0.0; 4],
            heave: Heave::default(),
            wheels_over_joints: Joints::default(),
            wheels: [WheelState::default(); 4],
        }
    }

    /// A car at `at` on the track, heading along it and rolling at `speed`
    /// m/s: wheels turning with the road, in the lowest gear that keeps the
    /// engine under 80 % of its limiter (the gear a sequential driver would
    /// have reached).
    pub fn rolling(params: CarParams, track: &Track, at: TrackPos, speed: f64) -> Car {
        let segment = &track.segments[at.segment];
        let (pos, yaw) = (segment.world(at.along, at.to_middle), segment.heading_at(at.along));
        // Located from its own segment: a walk from the start line may not
        // reach a point mid-lap.
        let mut car = Car::at_rest(params, pos, yaw, track.locate(pos, at.segment));
        let speed = speed.max(0.0);
        let p = &car.params;
        car.vel = [speed * yaw.cos(), speed * yaw.sin()];
        car.spin = [speed / p.tyre_radius[0], speed / p.tyre_radius[0], speed / p.tyre_radius[1], speed / p.tyre_radius[1]];
        let [tickover, limiter, _] = p.revs;
        let engine_at = |gear: usize| car.spin[RL] * p.gear_ratios[gear] * p.final_ratio;
        let top = (1..p.gear_ratios.len()).take_while(|&g| p.gear_ratios[g] > 0.0).last().unwrap_or(1);
        let gear = (1..=top).find(|&g| engine_at(g) < 0.8 * limiter).unwrap_or(top);
        car.engine = engine_at(gear).clamp(tickover, limiter);
        car.gear = gear as i32;
        // Set down on its springs as they would carry the road's curve there.
        let (grade, bank) = segment.slope_at(at.along);
        let level = (p.mass + car.fuel) * G * grade.cos() * bank.cos();
        let road_lift = speed * speed * segment.z_curvature_at(at.along);
        car.heave = Heave::settled(p, p.mass + car.fuel, p.by_axle(level), road_lift);
        car
    }

    /// Velocity in the car frame (x forward, y left), m/s.
    pub fn local_velocity(&self) -> [f64; 2] {
        let (c, s) = (self.yaw.cos(), self.yaw.sin());
        [self.vel[0] * c + self.vel[1] * s, -self.vel[0] * s + self.vel[1] * c]
    }

    /// Height of the CG above the road (SCR `z`), m.
    pub fn z(&self) -> f64 {
        self.params.gc_height + (self.ride[0] + self.ride[1]) / 2.0
    }

    /// The body's vertical speed on its springs over the road's vertical
    /// curve, m/s (SCR `speedZ` adds the road's own rise).
    pub fn heave_speed(&self) -> f64 {
        self.heave.body_speed(&self.params)
    }

    /// Wheel spin rates in SCR order FR, FL, RR, RL, rad/s.
    pub fn wheel_spin_scr(&self) -> [f64; 4] {
        [self.spin[FR], self.spin[FL], self.spin[RR], self.spin[RL]]
    }

    fn wheel_offset(&self, i: usize) -> [f64; 2] {
        let axle = i / 2;
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        [self.params.axle_x[axle], side * self.params.half_track[axle]]
    }

    /// Where the four wheels touch the road. Looked up once per control tick
    /// (a wheel moves under 2 m in one), which keeps a tick cheap.
    pub fn contacts(&self, track: &Track) -> [Contact; 4] {
        [0, 1, 2, 3].map(|i| self.contact(track, i))
    }

    /// A wheel's world position, given the yaw's cosine and sine.
    fn wheel_position(&self, i: usize, (c, s): (f64, f64)) -> [f64; 2] {
        let o = self.wheel_offset(i);
        [self.pos[0] + o[0] * c - o[1] * s, self.pos[1] + o[0] * s + o[1] * c]
    }

    /// Where a wheel touches: main track, side, or beyond.
    fn contact(&self, track: &Track, i: usize) -> Contact {
        let at = self.wheel_position(i, (self.yaw.cos(), self.yaw.sin()));
        let tp = track.locate(at, self.track_pos.segment);
        let seg = &track.segments[tp.segment];
        let to_right = seg.width / 2.0 - tp.to_middle;
        let beyond = tp.to_middle.abs() - seg.width / 2.0;
        let (border, side) = if tp.to_middle > 0.0 { (&seg.borders[0], &seg.sides[0]) } else { (&seg.borders[1], &seg.sides[1]) };
        let (surface, to_right) = if beyond <= 0.0 {
            (seg.surface, to_right)
        } else if tp.to_middle > 0.0 {
            let strip = if beyond <= border.width { border } else { side };
            (strip.surface, to_right - seg.width)
        } else if beyond <= border.width {
            (border.surface, to_right + border.width)
        } else {
            (side.surface, to_right + border.width + side.width)
        };
        // Only bumps need the direction: a smooth surface skips the trigonometry.
        let dir = if surface.roughness == 0.0 {
            [0.0; 2]
        } else {
            let heading = seg.heading_at(tp.along);
            [heading.cos(), heading.sin()]
        };
        Contact { surface, along: tp.along, to_right, at, dir }
    }

    /// The road's bump height under wheel `i`, m, from its contact.
    fn bump(&self, i: usize, contact: &Contact, yaw_cs: (f64, f64)) -> f64 {
        if contact.surface.roughness == 0.0 {
            return 0.0;
        }
        let p = self.wheel_position(i, yaw_cs);
        let d = [p[0] - contact.at[0], p[1] - contact.at[1]];
        let [dx, dy] = contact.dir;
        contact.surface.bump(contact.to_right + dx * d[1] - dy * d[0], contact.along + dx * d[0] + dy * d[1])
    }

    /// One physics step held on the grid: only the engine runs, in neutral.
    pub fn rev_in_neutral(&mut self, ctl: &Controls) {
        let p = &self.params;
        let accel = if ctl.accel.is_finite() { ctl.accel.clamp(0.0, 1.0) } else { 0.0 };
        let [tickover, limiter, _] = p.revs;
        let torque = if self.engine > limiter {
            0.0
        } else {
            let k = ENGINE_BRAKE * (self.engine - tickover) / (p.revs[2] - tickover);
            p.max_torque(self.engine) * (accel * (1.0 + k) - k)
        };
        self.engine = (self.engine + torque / p.engine_inertia * DT).clamp(tickover, p.revs[2]);
    }

    /// One physics step of [`DT`] on the given wheel contacts
    /// ([`Car::contacts`]).
    pub fn step(&mut self, ctl: &Controls, track: &Track, contacts: &[Contact; 4]) {
        let p = &self.params;
        let clamp = |v: f64, lo: f64, hi: f64| if v.is_finite() { v.clamp(lo, hi) } else { 0.0 };
        let steer = clamp(ctl.steer, -1.0, 1.0);
        let mut accel = clamp(ctl.accel, 0.0, 1.0);
        let brake = clamp(ctl.brake, 0.0, 1.0);
        let mut transfer = 1.0 - clamp(ctl.clutch, 0.0, 1.0);

        // Steering, rate-limited.
        let target = steer * p.steer_lock;
        let max_step = p.steer_rate * DT;
        self.steer_angle += (target - self.steer_angle).clamp(-max_step, max_step);
        let d = self.steer_angle;
        let (l, t) = (p.wheelbase, 2.0 * p.half_track[0]);
        let outer = |d: f64| (l * d.tan() / (l + t * d.tan().abs())).atan();
        // The inner wheel gets the full angle (steer > 0 turns left: FL inner).
        let wheel_steer = if d >= 0.0 { [d, outer(d), 0.0, 0.0] } else { [outer(d), d, 0.0, 0.0] };

        // Gearbox (transmission.cpp SimGearboxUpdate), in TORCS's order: the
        // step that takes a change still drives through the pedal (the
        // release starts on the next step); on every later step of the
        // release, with the pedal up, the clutch is opened (drive cut, the
        // engine free) and the accelerator capped at 0.1; new requests wait.
        // Only a change into neutral needs no release (first from neutral
        // does: the launch waits for it).
        if self.shift_left > 0.0 {
            self.shift_left -= DT;
            if self.shift_left > 0.0 && transfer > 0.99 {
                transfer = 0.0;
                accel = accel.min(RELEASE_ACCEL);
            }
        } else {
            let gear = ctl.gear.clamp(-1, 6);
            if gear != self.gear {
                self.gear = gear;
                self.shift_left = if gear == 0 { 0.0 } else { p.shift_time };
            }
        }
        let gear_index = if self.gear < 0 { 0 } else { self.gear as usize };
        let ratio = if self.gear == 0 { 0.0 } else { p.gear_ratios[gear_index] * p.final_ratio };

        // Engine torque (engine.cpp UpdateTq).
        let [tickover, limiter, revs_max] = p.revs;
        let torque = if self.engine > limiter {
            0.0
        } else {
            let k = ENGINE_BRAKE * (self.engine - tickover) / (revs_max - tickover);
            p.max_torque(self.engine) * (accel * (1.0 + k) - k)
        };
        self.fuel = (self.fuel - torque.abs() * self.engine * p.fuel_cons * 1e-7 * DT).max(0.0);

        // Aerodynamics in the car frame.
        let v = self.local_velocity();
        let vx = v[0];
        let v2 = vx * vx;
        let sum_ride = 2.0 * (self.ride[0] + self.ride[1]);
        let hm = 2.0 * (-3.0 * (1.5 * sum_ride).powi(4)).exp();
        let speed = v[0].hypot(v[1]);
        let cos_beta = if speed > 0.0 { (vx / speed).max(0.0) } else { 0.0 };
        let lift = [-p.clift[0] * v2 * hm * cos_beta, -p.clift[1] * v2 * hm * cos_beta];
        let forward = if vx > 0.0 { 1.0 } else { 0.0 };
        let wing_down = p.wing_z.map(|kz| -kz * v2 * forward);
        let wing_drag = p.wing_x.map(|kx| -kx * v2 * forward * (1.0 + self.damage / 10000.0));
        let drag = -vx.signum() * p.drag * v2 * (1.0 + self.damage / 10000.0) - (wing_drag[0] + wing_drag[1]);
        // Downforce per axle (positive = pushing down): the ground effect at
        // each axle, each wing's by its lever arms, and the wings' drag
        // times their height, which car.cpp adds to the pitch moment with
        // the sign of a nose-down moment (the physical one would lift it).
        let front_wings = wing_down[0] * p.wing_front_share[0] + wing_down[1] * p.wing_front_share[1];
        let pitch = (wing_drag[0] * p.wing_height[0] + wing_drag[1] * p.wing_height[1]) / p.wheelbase;
        let down = [
            -lift[0] + front_wings + pitch,
            -lift[1] + wing_down[0] + wing_down[1] - front_wings - pitch,
        ];

        // The road's slope under the car: gravity presses it into the road
        // by its cosines and pulls it downhill and down the banking in the
        // road's plane (a flat road: exactly the flat car).
        let seg = &track.segments[self.track_pos.segment];
        let (grade, bank) = seg.slope_at(self.track_pos.along);
        let (g_along, g_left) = (-G * grade.sin(), -G * bank.sin() * grade.cos());
        let (ch, sh) = {
            let h = seg.heading_at(self.track_pos.along);
            (h.cos(), h.sin())
        };
        let downhill = [g_along * ch - g_left * sh, g_along * sh + g_left * ch];

        // Loads: static weight, fuel, downforce, the lateral transfer, and the
        // road's vertical curve and the pitch through the body's springs. A car held
        // to the curve presses into a dip and goes light over a crest by up
        // to m v^2 d2z/ds2 (over e-track-2's crest at 1,880 m at 150 km/h
        // that is 0.98 g: the car keeps little but its downforce, and
        // TORCS's car runs wide there); its body takes it on its springs,
        // with their lag and overshoot, and rises over the crest on them
        // (RESULTS section 17), the road's curve coming as kicks at the
        // joints of its profile, where over a crest the wheels leave the
        // road for a few steps (section 19).
        let m = p.mass + self.fuel;
        let v_along = self.vel[0] * ch + self.vel[1] * sh;
        let weight = (m * G * grade.cos() * bank.cos()).max(0.0);
        let level_axle = p.by_axle(weight);
        self.wheels_over_joints.cross(track, &self.track_pos, p.axle_x, v_along, &mut self.heave);
        // The longitudinal load transfer goes through the springs too (car.cpp
        // pitches the body by the tyres' forces times the CG's height): taken
        // at once, as the simulator did, the generalist's weave at 256 km/h on
        // e-track-4 grew until it left the track where TORCS's car held on
        // (RESULTS section 19). The springs never pull, so no axle is lifted
        // beyond its load.
        let long_transfer = self.last_total[0] * (p.gc_height + (self.ride[0] + self.ride[1]) / 2.0) / p.wheelbase;
        let sprung = self.heave.step(p, m, level_axle, long_transfer);
        let mut fz = [0.0; 4];
        for axle in 0..2 {
            let axle_load = level_axle[axle] + sprung[axle] + down[axle];
            let flying = self.wheels_over_joints.fly(axle, axle_load);
            let half = axle_load.max(0.0) / 2.0;
            let lat = (self.last_axle_fy[axle] * p.roll_centre[axle] / (2.0 * p.half_track[axle])).clamp(-half, half);
            // Lateral force to the left loads the right wheels.
            fz[2 * axle] = if flying { 0.0 } else { (axle_load / 2.0 - lat).max(0.0) };
            fz[2 * axle + 1] = if flying { 0.0 } else { (axle_load / 2.0 + lat).max(0.0) };
            // Quasi-static heave from the extra load over the static weight
            // (downforce, fuel), and the springs' own (the road's curve, the
            // pitch).
            let extra = (axle_load - sprung[axle] - level_axle[axle] * p.mass / m) / 2.0;
            let ride = p.ride_height[axle] - extra / p.wheel_rate - self.heave.compression[axle];
            if ride <= 0.0 {
                self.damage += self.heave.bottom_out(axle, [&contacts[2 * axle].surface, &contacts[2 * axle + 1].surface]);
            }
            self.ride[axle] = ride.clamp(0.01, 0.3);
        }
        // Road bumps (rttrack.cpp, susp.cpp): the wheel follows the road
        // while the body, far slower, does not, so a bump loads its spring and
        // damper on top of the quasi-static load (the two never pull). A
        // wheel with mass that flies over short bumps (tried, TORCS's 20 kg)
        // took g-track-1 further from TORCS: +2.2 % against -0.7 %. On
        // average the bumps add no load (see BODY_SETTLING).
        let yaw_cs = (self.yaw.cos(), self.yaw.sin());
        for (i, contact) in contacts.iter().enumerate() {
            let bump = self.bump(i, contact, yaw_cs);
            let first = self.last_bump[i].is_nan();
            let rate = if first { 0.0 } else { (bump - self.last_bump[i]) / DT };
            self.last_bump[i] = bump;
            let extra = if bump != 0.0 || rate != 0.0 {
                let b = p.bellcrank;
                p.wheel_rate * bump + b * damper_force(&p.dampers[i / 2], b * rate)
            } else {
                0.0
            };
            if first {
                // A car set down on the road has settled on its springs.
                self.bump_bias[i] = extra;
            }
            if extra != 0.0 || self.bump_bias[i] != 0.0 {
                let quasi_static = fz[i];
                fz[i] = (quasi_static + extra - self.bump_bias[i]).max(0.0);
                self.bump_bias[i] += (fz[i] - quasi_static) * DT / BODY_SETTLING;
            }
        }

        // Tyres (wheel.cpp).
        let [b, c, e] = p.tyre_bce;
        let [lf_min, lf_max] = p.load_factor;
        let lf_k = ((1.0 - lf_min) / (lf_max - lf_min)).ln();
        let (mut fx_tot, mut fy_tot, mut mz) = (0.0, 0.0, 0.0);
        let mut spin_torque = [0.0; 4];
        let mut axle_fy = [0.0; 2];
        let mut rolling = 0.0;
        for i in 0..4 {
            let axle = i / 2;
            let o = self.wheel_offset(i);
            let wv = [v[0] - self.yaw_rate * o[1], v[1] + self.yaw_rate * o[0]];
            let ws = wheel_steer[i];
            let (cs, sn) = (ws.cos(), ws.sin());
            let vt = wv[0] * cs + wv[1] * sn;
            let vn = -wv[0] * sn + wv[1] * cs;
            let radius = p.tyre_radius[axle];
            let surface = contacts[i].surface;
            rolling += fz[i] * surface.rolling_resistance;
            // Below a crawl the slip is taken against 0.05 m/s, so a car at
            // rest can pull away (TORCS relies on tiny numerical speeds).
            let vref = vt.abs().max(0.05);
            let sx = (vt - self.spin[i] * radius) / vref;
            let sa = vn.atan2(vt.abs().max(1e-3));
            let sy = sa.sin();
            let s = sx.hypot(sy);
            let wheel_speed = wv[0].hypot(wv[1]);
            self.wheels[i] = WheelState { load: fz[i], slip_side: sy * wheel_speed, slip_accel: sx * wheel_speed };
            let (mut ft, mut fn_) = (0.0, 0.0);
            if s > 1e-9 && fz[i] > 0.0 {
                let s1 = s.min(1.5);
                let bs = b * s1;
                let mut f = (c * (bs * (1.0 - e) + e * bs.atan()).atan()).sin() * (1.0 + p.skid_factor * s1);
                let mu = p.tyre_mu * (lf_min + (lf_max - lf_min) * (lf_k * fz[i] / p.op_load[axle]).exp());
                f *= fz[i] * mu * surface.friction * p.camber_factor[axle];
                ft = -f * sx / s;
                fn_ = -f * sy / s;
            }
            // TORCS's relaxation: the mean of this step's and the last.
            let prev = self.last_force[i];
            ft = (ft + prev[0]) / 2.0;
            fn_ = (fn_ + prev[1]) / 2.0;
            self.last_force[i] = [ft, fn_];
            let fx = ft * cs - fn_ * sn;
            let fy = ft * sn + fn_ * cs;
            fx_tot += fx;
            fy_tot += fy;
            axle_fy[axle] += fy;
            mz += -fx * o[1] + fy * o[0];
            spin_torque[i] = ft * radius;
        }
        self.last_total = [fx_tot, fy_tot];
        self.last_axle_fy = axle_fy;

        // Drivetrain: rear drive, torque to the wheels through the clutch
        // (transmission.cpp), split by the differential; the fronts roll free.
        let drive = torque * ratio * (3.0 * transfer).min(1.0);
        let efficiency = p.gear_efficiency[gear_index];
        let driven_inertia = p.gear_inertia[gear_index] * ratio * ratio / 2.0 + p.wheel_inertia / efficiency;
        let mut raw = self.spin;
        for i in [FL, FR] {
            raw[i] -= DT * spin_torque[i] / p.wheel_inertia;
            raw[i] = brake_spin(raw[i], brake * p.brake_torque[0] * DT / p.wheel_inertia);
        }
        let brake_dw = brake * p.brake_torque[1] * DT / driven_inertia;
        // TORCS's first axis of the rear differential is the right wheel.
        let rear = differential(p.differential, drive, [self.spin[RR], self.spin[RL]], [spin_torque[RR], spin_torque[RL]], driven_inertia);
        [raw[RR], raw[RL]] = rear.map(|w| brake_spin(w, brake_dw));

        // Engine speed (engine.cpp SimEngineUpdateRpm): locked to the wheels
        // in gear through the clutch; free while it is open (the pedal
        // pressed, or a release after a shift).
        let axle_spin = (raw[RL] + raw[RR]) / 2.0;
        let free = self.engine + torque / p.engine_inertia * DT;
        let engaged = ratio != 0.0 && transfer > 0.01;
        if engaged {
            let t4 = transfer.powi(4);
            self.engine = axle_spin * ratio * t4 + free * (1.0 - t4);
        } else {
            self.engine = free;
        }
        self.engine = self.engine.max(tickover);
        if self.engine > revs_max {
            self.engine = revs_max;
            // The limit holds the wheels back, keeping their difference's proportion.
            if engaged && axle_spin != 0.0 {
                let scale = revs_max / ratio / axle_spin;
                raw[RL] *= scale;
                raw[RR] *= scale;
            }
        }
        self.spin = raw;

        // Body: rolling resistance, drag, then semi-implicit Euler in the world.
        let mut fx_body = fx_tot + drag;
        if speed > 0.01 {
            let roll = rolling.min(m * speed / DT);
            fx_body -= roll * v[0] / speed;
            fy_tot -= roll * v[1] / speed;
        }
        let (cy, sy) = yaw_cs;
        let acc = [(fx_body * cy - fy_tot * sy) / m + downhill[0], (fx_body * sy + fy_tot * cy) / m + downhill[1]];
        self.vel[0] += acc[0] * DT;
        self.vel[1] += acc[1] * DT;
        // Rolling resistance also damps the yaw (car.cpp): a moment of the
        // summed resistance times half the wheelbase, and TORCS compares the
        // deceleration it gives (rad/s^2) with the yaw rate itself (rad/s), so
        // below that rate the moment takes the whole rate away per second. On
        // g-track-1's asphalt (0.02) it is ~0.3 rad/s^2: it holds a drift in.
        let damping = rolling * p.wheelbase / 2.0;
        let yaw_damping = if damping / p.izz > self.yaw_rate.abs() { self.yaw_rate * p.izz } else { self.yaw_rate.signum() * damping };
        self.yaw_rate = (self.yaw_rate + (mz - yaw_damping) / p.izz * DT).clamp(-9.0, 9.0);
        self.pos[0] += self.vel[0] * DT;
        self.pos[1] += self.vel[1] * DT;
        self.yaw = wrap_angle(self.yaw + self.yaw_rate * DT);
        self.track_pos = track.locate(self.pos, self.track_pos.segment);
        self.collide(track);
    }

    /// The barriers at the outer edges of the borders and sides, met by the
    /// body's corners (collide.cpp SimCarCollideXYScene): a corner past one
    /// pushes the car back in; the barrier's friction takes that share of
    /// the corner's speed into it and turns it into a spin, its rebound
    /// takes that share again, and the hit does damage.
    fn collide(&mut self, track: &Track) {
        let (c, s) = (self.yaw.cos(), self.yaw.sin());
        let [length, width] = self.params.body;
        for (fx, fy) in [(0.5, 0.5), (0.5, -0.5), (-0.5, 0.5), (-0.5, -0.5)] {
            // The corner relative to the centre of gravity, world frame.
            let r = [fx * length * c - fy * width * s, fx * length * s + fy * width * c];
            let tp = track.locate([self.pos[0] + r[0], self.pos[1] + r[1]], self.track_pos.segment);
            let seg = &track.segments[tp.segment];
            let (i, side) = if tp.to_middle > 0.0 { (0, 1.0) } else { (1, -1.0) };
            let depth = tp.to_middle.abs() - (seg.width / 2.0 + seg.borders[i].width + seg.sides[i].width);
            if depth <= 0.0 {
                continue;
            }
            // The barrier's normal, pointing back at the track.
            let h = seg.heading_at(tp.along);
            let n = [h.sin() * side, -h.cos() * side];
            self.pos[0] += n[0] * depth;
            self.pos[1] += n[1] * depth;
            let barrier = &seg.barriers[i];
            // The corner's speed along the normal (negative: into the barrier).
            let into = n[0] * (self.vel[0] - self.yaw_rate * r[1]) + n[1] * (self.vel[1] + self.yaw_rate * r[0]);
            // The hit's damage goes by the centre's speed before the barrier acts.
            let speed = self.vel[0].hypot(self.vel[1]).max(1.0);
            let cos_a = (self.vel[0] * n[0] + self.vel[1] * n[1]) / speed;
            let hit = speed * cos_a * cos_a;
            let taken = into * barrier.friction;
            self.vel[0] -= n[0] * taken;
            self.vel[1] -= n[1] * taken;
            self.yaw_rate = (self.yaw_rate - (n[0] * r[0] + n[1] * r[1]) * taken / 10.0).clamp(-6.0, 6.0);
            if into < 0.0 {
                self.damage += barrier.damage * (0.5 * hit * hit + 0.005 * (1.0 - cos_a).abs() * speed) * SKILL_DAMAGE;
                self.vel[0] -= n[0] * into * barrier.rebound;
                self.vel[1] -= n[1] * into * barrier.rebound;
            }
        }
        self.track_pos = track.locate(self.pos, self.track_pos.segment);
    }
}

/// Drives a car from `track`'s pole for `steps` steps at full throttle, the
/// steering swinging and the gears going up: the first step after which its
/// state is not finite, with the car then (the car fuzz target's check, and
/// its regression tests').
pub fn first_non_finite_step(params: CarParams, track: &Track, steps: usize) -> Option<(usize, Box<Car>)> {
    let (pos, yaw) = track.grid_slot(0);
    let mut car = Car::new(params, track, pos, yaw);
    for step in 0..steps {
        let ctl = Controls { steer: (step as f64 * 0.1).sin(), accel: 1.0, brake: 0.0, clutch: 0.0, gear: 1 + step as i32 / 40 };
        let contacts = car.contacts(track);
        car.step(&ctl, track, &contacts);
        let state = [car.pos[0], car.pos[1], car.vel[0], car.vel[1], car.yaw, car.yaw_rate, car.engine];
        if !state.iter().chain(&car.spin).all(|v| v.is_finite()) {
            return Some((step, Box::new(car)));
        }
    }
    None
}
