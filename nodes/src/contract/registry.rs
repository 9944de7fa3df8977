//! The suite's node executables, what a launcher must tell each of them, and what each writes
//! back: the table `eots launch` plans a run from.

/// A parameter whose value a launcher derives for a node (from its own config or run folder),
/// unless the launch config's `parameters` sets it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaunchParam {
    /// `config_file`: the run's gimbal config.
    ConfigFile,
    /// `lockstep`: from the run's time mode.
    Lockstep,
    /// `duration_s`: the run's length.
    DurationS,
    /// `stats_path`: the node's stats file in the run folder ([`StatsFile`]).
    StatsPath,
    /// `summary_path`: the analyzer's summary in the run folder.
    SummaryPath,
    /// `path`: the recorder's bag.
    BagPath,
    /// `topics`: what the recorder records (launch config `record.topics`).
    RecordTopics,
}

impl LaunchParam {
    /// The ROS parameter's name.
    pub fn name(self) -> &'static str {
        match self {
            LaunchParam::ConfigFile => "config_file",
            LaunchParam::Lockstep => "lockstep",
            LaunchParam::DurationS => "duration_s",
            LaunchParam::StatsPath => "stats_path",
            LaunchParam::SummaryPath => "summary_path",
            LaunchParam::BagPath => "path",
            LaunchParam::RecordTopics => "topics",
        }
    }
}

/// Which report a node writes at its `stats_path` / `summary_path` (`super::reports`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatsFile {
    /// [`PlantStats`](super::reports::PlantStats)
    Plant,
    /// [`ControllerStats`](super::reports::ControllerStats)
    Controller,
    /// [`RecorderStats`](super::reports::RecorderStats)
    Recorder,
    /// [`AnalyzerSummary`](super::reports::AnalyzerSummary), at `summary_path`
    AnalyzerSummary,
}

/// One node executable of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeSpec {
    pub executable: &'static str,
    /// The closed loop cannot run without it.
    pub loop_member: bool,
    /// What the launcher passes it, besides `use_sim_time` (every node gets that).
    pub launch_params: &'static [LaunchParam],
    pub writes: Option<StatsFile>,
}

use LaunchParam::*;

/// Every node of the suite, in the order a person reads the loop.
pub const NODES: [NodeSpec; 6] = [
    NodeSpec {
        executable: "disturbance_source",
        loop_member: true,
        launch_params: &[ConfigFile],
        writes: None,
    },
    NodeSpec {
        executable: "gimbal_plant",
        loop_member: true,
        launch_params: &[ConfigFile, Lockstep, DurationS, StatsPath],
        writes: Some(StatsFile::Plant),
    },
    NodeSpec {
        executable: "stabilization_controller",
        loop_member: true,
        launch_params: &[ConfigFile, StatsPath],
        writes: Some(StatsFile::Controller),
    },
    NodeSpec {
        executable: "los_analyzer",
        loop_member: true,
        launch_params: &[ConfigFile, DurationS, SummaryPath],
        writes: Some(StatsFile::AnalyzerSummary),
    },
    // Not a loop member: it takes the controller's place for a bench experiment.
    NodeSpec {
        executable: "identifier",
        loop_member: false,
        launch_params: &[ConfigFile],
        writes: None,
    },
    NodeSpec {
        executable: "recorder",
        loop_member: false,
        launch_params: &[RecordTopics, BagPath, StatsPath],
        writes: Some(StatsFile::Recorder),
    },
];

/// The node spec of `executable`, if it is one of the suite's.
pub fn node(executable: &str) -> Option<&'static NodeSpec> {
    NODES.iter().find(|n| n.executable == executable)
}

/// Every executable's name, in [`NODES`] order.
pub fn executables() -> impl Iterator<Item = &'static str> {
    NODES.iter().map(|n| n.executable)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_node_is_a_binary_of_this_crate() {
        let bins = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/bin");
        for exe in executables() {
            let file = bins.join(format!("{exe}.rs"));
            let dir = bins.join(exe).join("main.rs");
            assert!(file.is_file() || dir.is_file(), "{exe}: no src/bin/{exe}");
        }
        assert_eq!(std::fs::read_dir(&bins).unwrap().count(), NODES.len());
    }
}
