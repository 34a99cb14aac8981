//! `cdpr`: one command for the whole system. Argument parsing and dispatch only; the
//! work lives in the library crates (`cdpr-model`, ...).

mod args;
mod cmd;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cdpr",
    version,
    about = "Teleoperation middleware for a cable-driven parallel robot with a spherical wrist"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Everything the model says about one plate pose: lengths, W, wrench, J_w, q, theta_e.
    Pose(cmd::pose::PoseArgs),
    /// The static workspace on a grid: R_S, N_S, CSV, JSON and PNG.
    Workspace(cmd::workspace::WorkspaceArgs),
    /// Search the cable arrangements for the largest static workspace.
    Arrange(cmd::arrange::ArrangeArgs),
    /// Run a trajectory through a controller and the simulated plant: CSV, JSON and PNG.
    Simulate(cmd::simulate::SimulateArgs),
    /// The real-time core loop on the iceoryx2 services (until SIGINT/SIGTERM).
    Core(cmd::core::CoreArgs),
    /// The plant simulator as a drive process on the iceoryx2 drive services.
    Sim(cmd::sim::SimArgs),
    /// The Zenoh bridge: remote commands in (with arbitration), telemetry out.
    Bridge(cmd::bridge::BridgeArgs),
    /// A remote operator over Zenoh: scripted commands, or `keys` for keyboard teleop.
    Teleop(cmd::teleop::TeleopArgs),
    /// The terminal UI: tensions, pose, sphere rates, loop health; operator console.
    Tui(cmd::tui::TuiArgs),
    /// Everything on the simulated robot: core + sim + bridge + TUI (or --headless).
    Up(cmd::up::UpArgs),
    /// Record every iceoryx2 stream into an MCAP file (until SIGINT/SIGTERM or --duration).
    Record(cmd::record::RecordArgs),
    /// What a recording holds: channels, counts, rates, gaps, drops.
    Info(cmd::info::InfoArgs),
    /// Export a recording as one CSV per channel.
    Export(cmd::export::ExportArgs),
    /// Publish a recording's telemetry and events on iceoryx2 (PLAYBACK flag set).
    Play(cmd::play::PlayArgs),
    /// Steer a running `cdpr play --to zenoh`: status, pause, resume, seek S, rate X.
    Player(cmd::player::PlayerArgs),
    /// Re-run the core's tick on a recording's commands and feedback; compare setpoints.
    Replay(cmd::replay::ReplayArgs),
    /// The robot as a URDF (what the ROS 2 node publishes on robot_description).
    Urdf(cmd::urdf::UrdfArgs),
}

fn main() -> std::process::ExitCode {
    init_tracing();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Pose(a) => cmd::pose::run(a),
        Command::Workspace(a) => cmd::workspace::run(a),
        Command::Arrange(a) => cmd::arrange::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Core(a) => cmd::core::run(a),
        Command::Sim(a) => cmd::sim::run(a),
        Command::Bridge(a) => cmd::bridge::run(a),
        Command::Teleop(a) => cmd::teleop::run(a),
        Command::Tui(a) => cmd::tui::run(a),
        Command::Up(a) => cmd::up::run(a),
        Command::Record(a) => cmd::record::run(a),
        Command::Info(a) => cmd::info::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Play(a) => cmd::play::run(a),
        Command::Player(a) => cmd::player::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Urdf(a) => cmd::urdf::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Logs go to stderr (stdout is for results, human or `--json`); `RUST_LOG` filters them.
fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}
