//! Reading a gimbal config (`eots-gimbal-config/1`) and the disturbance profile it names: the
//! one loader the CLI and the nodes share.

use std::path::Path;

use eots_core::gimbal_config::GimbalConfig;
use eots_core::profile::DisturbanceProfile;

/// The paper's config (`launch_configs/paper.yaml`), built in so everything runs with no files.
pub const PAPER_CONFIG: &str = include_str!("../../launch_configs/paper.yaml");

/// How a config names the embedded paper profile.
pub const EMBEDDED_PAPER_PROFILE: &str = "embedded:paper";

/// A config and the profile it names.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    pub config: GimbalConfig,
    pub profile: DisturbanceProfile,
    /// Where it came from, for messages.
    pub name: String,
}

/// Read a profile YAML; `None` or `paper` is the embedded paper profile.
pub fn load_profile(path: Option<&Path>) -> Result<(DisturbanceProfile, String), String> {
    match path {
        None => Ok((
            eots_core::paper::paper_profile(),
            EMBEDDED_PAPER_PROFILE.into(),
        )),
        Some(p) if p == Path::new("paper") || p == Path::new(EMBEDDED_PAPER_PROFILE) => Ok((
            eots_core::paper::paper_profile(),
            EMBEDDED_PAPER_PROFILE.into(),
        )),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("{}: cannot read profile: {e}", p.display()))?;
            let profile = DisturbanceProfile::from_yaml(&text)
                .map_err(|e| format!("{}: {e}", p.display()))?;
            Ok((profile, p.display().to_string()))
        }
    }
}

/// Read `path` (`None`: the embedded paper config) and its profile, relative to the config's
/// folder; the embedded config, and `embedded:paper`, use the embedded paper profile.
pub fn load_gimbal_config(path: Option<&Path>) -> Result<LoadedConfig, String> {
    let Some(p) = path else {
        let config = GimbalConfig::from_yaml(PAPER_CONFIG)
            .map_err(|e| format!("embedded:launch_configs/paper.yaml: {e}"))?;
        return Ok(LoadedConfig {
            config,
            profile: eots_core::paper::paper_profile(),
            name: "embedded:launch_configs/paper.yaml".into(),
        });
    };
    let name = p.display().to_string();
    let text =
        std::fs::read_to_string(p).map_err(|e| format!("{name}: cannot read config: {e}"))?;
    let config = GimbalConfig::from_yaml(&text).map_err(|e| format!("{name}: {e}"))?;
    let wanted = config.disturbance.profile.as_str();
    let profile = if wanted == EMBEDDED_PAPER_PROFILE {
        eots_core::paper::paper_profile()
    } else {
        let file = p.parent().unwrap_or(Path::new(".")).join(wanted);
        load_profile(Some(&file))
            .map_err(|e| format!("{name}: disturbance.profile: {e}"))?
            .0
    };
    Ok(LoadedConfig {
        config,
        profile,
        name,
    })
}
