//! `pinpoint calibrate geometry`: the stations' poses refined from recordings of the pen
//! resting at several places (cfclient's "geometry estimation"), written as a new stations
//! YAML. One station stays as the file has it, so the tracker frame does not move.

use crate::atomic_file::write_atomically;
use crate::calibration_capture::survey_place;
use crate::output_paths::{self, PathArg};
use crate::pen_input::PenInputArgs;
use anyhow::{bail, Context, Result};
use base::frames::pose_to_parts;
use drivers::DECK_BAUD;
use drivers::{refine_geometry, BundleConfig, MIN_PLACES_PER_STATION};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `pinpoint calibrate geometry`.
#[derive(Debug, clap::Args)]
pub struct GeometryArgs {
    /// A byte file recorded from the deck while the pen rested at one place; give one per
    /// place (at least two, better four or more spread over the volume and in height).
    #[arg(long = "place", required = true, value_parser = crate::options::existing_file)]
    pub places: Vec<PathBuf>,
    /// The stations to refine: a cfclient system configuration YAML, or `demo`.
    #[arg(long)]
    pub stations: String,
    /// Pen profile: `lighthouse-deck`, `crazyflie` or a TOML file.
    #[arg(long, default_value = "lighthouse-deck")]
    pub pen: String,
    /// Stations YAML to write (calibrations as given, poses refined).
    #[arg(long)]
    pub out: PathBuf,
    /// The station kept as given (it fixes the tracker frame); default: the lowest id of
    /// those seen at the most places.
    #[arg(long)]
    pub fixed_station: Option<u8>,
    /// Fewest sweeps of a sensor at a place to use it.
    #[arg(long, default_value_t = 50, value_parser = crate::options::count32(1, 1_000_000))]
    pub min_sweeps: u32,
    /// A place whose tracked positions spread further than this (RMS about their mean, mm)
    /// is refused: the pen moved while it was recorded.
    #[arg(long, default_value_t = 10.0, value_parser = crate::options::positive(1000.0))]
    pub max_spread_mm: f64,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// What one place's recording gave besides its survey.
/// Runs the subcommand.
pub(crate) fn run(args: GeometryArgs) -> Result<()> {
    let mut inputs: Vec<PathArg> = args
        .places
        .iter()
        .map(|p| PathArg::new("--place", p))
        .collect();
    if let Some(p) = output_paths::if_file(&args.stations) {
        inputs.push(PathArg::new("--stations", p));
    }
    output_paths::check(&inputs, &[PathArg::new("--out", &args.out)], &[])?;
    if args.places.len() < MIN_PLACES_PER_STATION {
        bail!(
            "--place: {} given; the stations' poses need the pen at {MIN_PLACES_PER_STATION} or more places",
            args.places.len()
        );
    }
    let mut base = crate::pen_input::load_stations(&args.stations)?;
    let input = |path: Option<&PathBuf>| PenInputArgs {
        serial: None,
        input: path.cloned(),
        pace: false,
        baud: DECK_BAUD,
        pen: args.pen.clone(),
        stations: args.stations.clone(),
    };
    let profile = input(None).profile()?;
    let (mut surveys, mut places) = (Vec::new(), Vec::new());
    for path in &args.places {
        let (survey, place) = survey_place(&input(Some(path)), &profile, &mut base)
            .with_context(|| format!("--place {}", path.display()))?;
        if place.spread_m * 1e3 > args.max_spread_mm {
            bail!(
                "--place {}: the pen's positions spread {:.1} mm RMS (over --max-spread-mm {}): it moved while recorded",
                path.display(),
                place.spread_m * 1e3,
                args.max_spread_mm
            );
        }
        surveys.push(survey);
        places.push(place);
    }
    let config = BundleConfig {
        min_sweeps: args.min_sweeps,
        fixed_station: args.fixed_station,
        ..BundleConfig::default()
    };
    let refined = refine_geometry(&base, &profile, &surveys, &config)
        .context("cannot refine the station geometry")?;
    write_atomically(&args.out, refined.stations.to_yaml().as_bytes())?;
    let stations: Vec<_> = refined
        .shifts
        .iter()
        .filter_map(|shift| {
            let station = refined.stations.by_id(shift.id)?;
            let (position, quaternion) = pose_to_parts(&station.tracker_from_station);
            Some(json!({
                "id": shift.id,
                "position": position,
                "quaternion": quaternion,
                "moved_mm": shift.moved_m * 1e3,
                "turned_mrad": shift.turned_rad * 1e3,
                "position_sigma_mm": shift.position_sigma_m * 1e3,
                "orientation_sigma_mrad": shift.orientation_sigma_rad * 1e3,
            }))
        })
        .collect();
    if args.json {
        let rows: Vec<_> = args
            .places
            .iter()
            .zip(&places)
            .zip(&refined.tracker_from_pen)
            .map(|((path, place), pose)| {
                json!({
                    "file": path.display().to_string(),
                    "sweeps": place.sweeps,
                    "solved": place.solved,
                    "spread_mm": place.spread_m * 1e3,
                    "position": pose_to_parts(pose).0,
                })
            })
            .collect();
        println!(
            "{}",
            json!({
                "places": rows,
                "fixed_station": refined.fixed_station,
                "stations": stations,
                "kept": refined.kept,
                "rms_before_rad": refined.rms_before_rad,
                "rms_after_rad": refined.rms_after_rad,
                "angles": refined.angles,
                "parameters": refined.parameters,
                "iterations": refined.iterations,
                "out": args.out.display().to_string(),
            })
        );
        return Ok(());
    }
    for (path, place) in args.places.iter().zip(&places) {
        println!(
            "place {}: {} sweeps, {} solved, spread {:.2} mm",
            path.display(),
            place.sweeps,
            place.solved,
            place.spread_m * 1e3
        );
    }
    println!(
        "station {} kept as given; angle residual {:.1} µrad before, {:.1} µrad after ({} angles, {} parameters)",
        refined.fixed_station,
        refined.rms_before_rad * 1e6,
        refined.rms_after_rad * 1e6,
        refined.angles,
        refined.parameters
    );
    for shift in &refined.shifts {
        println!(
            "station {}: moved {:.1} mm, turned {:.2} mrad (± {:.1} mm, ± {:.2} mrad)",
            shift.id,
            shift.moved_m * 1e3,
            shift.turned_rad * 1e3,
            shift.position_sigma_m * 1e3,
            shift.orientation_sigma_rad * 1e3
        );
    }
    for id in &refined.kept {
        println!("station {id}: seen at fewer than {MIN_PLACES_PER_STATION} places, kept as given");
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
