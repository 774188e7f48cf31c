//! A robot crosses a room while a person walks across its path: one control period per loop
//! iteration, as a simulator would call safehri. The simulator here is a double integrator for
//! the robot and a person walking at constant speed; safehri answers with the safe acceleration
//! and its model of the person.
//!
//! `cargo run --release --example crossing [risk_neutral|risk_seeking|risk_averse]`
//! prints one line per second and a summary; it exits with status 1 if the robot ever came
//! closer than d_min.

use safehri::nalgebra::{Vector2, Vector4};
use safehri::{Config, HumanObservation, Observation, PlanarAgent, Strategy};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut config = Config::default();
    config.explore.strategy = match std::env::args().nth(1).as_deref() {
        None | Some("risk_neutral") => Strategy::RiskNeutral,
        Some("risk_seeking") => Strategy::RiskSeeking,
        Some("risk_averse") => Strategy::RiskAverse,
        Some(other) => return Err(format!("unknown strategy `{other}`").into()),
    };
    let (dt, d_min) = (config.dt, config.safety.d_min);
    let mut agent = PlanarAgent::new(config)?;

    // Robot from the left to the right; the person from the bottom to the top, so that the
    // straight paths meet near the middle at about the same time.
    let mut robot = Vector4::new(-6.0, 0.0, 0.0, 0.0);
    let robot_goal = Vector2::new(6.0, 0.0);
    let mut person = Vector4::new(0.0, -4.0, 0.0, 1.0);
    let person_goal = Vector2::new(0.0, 6.0);

    let mut closest = f64::INFINITY;
    let mut interventions = 0;
    for k in 0..120 {
        let humans = [HumanObservation::new(person, person_goal)];
        let out = agent.step(&Observation {
            robot,
            robot_goal,
            humans: &humans,
            external_reference: None,
        })?;
        interventions = out.interventions;
        // The simulator applies the safe acceleration for one period.
        let u = Vector2::new(out.u[0], out.u[1]);
        let (p, v) = (
            robot.fixed_rows::<2>(0).into_owned(),
            robot.fixed_rows::<2>(2).into_owned(),
        );
        let (p, v) = (p + v * dt + u * (0.5 * dt * dt), v + u * dt);
        robot = Vector4::new(p.x, p.y, v.x, v.y);
        // The person walks on at 1 m/s and stops at the goal.
        let vy = if person.y < person_goal.y { 1.0 } else { 0.0 };
        person = Vector4::new(person.x, person.y + vy * dt, 0.0, vy);
        let d = (robot.fixed_rows::<2>(0) - person.fixed_rows::<2>(0)).norm();
        closest = closest.min(d);
        if k % 10 == 0 {
            println!(
                "t = {:4.1} s  robot ({:5.2}, {:5.2})  person ({:5.2}, {:5.2})  d = {:5.2} m  phi = {:7.2}  {}",
                k as f64 * dt,
                robot.x,
                robot.y,
                person.x,
                person.y,
                d,
                out.phi,
                if out.intervention { "monitor acted" } else { "" }
            );
        }
    }
    println!(
        "closest approach {closest:.2} m (d_min {d_min} m), {} interventions, robot at ({:.2}, {:.2})",
        interventions,
        robot.x,
        robot.y
    );
    if closest < d_min {
        std::process::exit(1);
    }
    Ok(())
}
