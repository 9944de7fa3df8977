//! The gimbal config a node runs on: the `config_file` parameter, or the embedded paper config.

use std::path::Path;

use eots_core::gimbal_config::GimbalConfig;
use eots_core::profile::DisturbanceProfile;

/// The paper's config (`launch_configs/paper.yaml`), built in so the suite runs with no files.
pub const PAPER_CONFIG: &str = include_str!("../../launch_configs/paper.yaml");

/// A config and the profile it names.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    pub config: GimbalConfig,
    pub profile: DisturbanceProfile,
    /// Where it came from, for messages.
    pub name: String,
}

/// Read `path` ("" for the embedded paper config) and its disturbance profile, relative to the
/// config's folder (the embedded config uses the embedded paper profile).
pub fn load(path: &str) -> Result<LoadedConfig, String> {
    if path.is_empty() {
        let config = GimbalConfig::from_yaml(PAPER_CONFIG).map_err(|e| e.to_string())?;
        return Ok(LoadedConfig {
            config,
            profile: eots_core::paper::paper_profile(),
            name: "embedded:launch_configs/paper.yaml".into(),
        });
    }
    let p = Path::new(path);
    let text = std::fs::read_to_string(p).map_err(|e| format!("{path}: {e}"))?;
    let config = GimbalConfig::from_yaml(&text).map_err(|e| format!("{path}: {e}"))?;
    let wanted = config.disturbance.profile.as_str();
    let profile = if wanted == "paper" || wanted == "embedded:paper" {
        eots_core::paper::paper_profile()
    } else {
        let file = p.parent().unwrap_or(Path::new(".")).join(wanted);
        let text = std::fs::read_to_string(&file)
            .map_err(|e| format!("{path}: disturbance.profile {}: {e}", file.display()))?;
        DisturbanceProfile::from_yaml(&text)
            .map_err(|e| format!("{path}: disturbance.profile {}: {e}", file.display()))?
    };
    Ok(LoadedConfig {
        config,
        profile,
        name: path.to_string(),
    })
}
