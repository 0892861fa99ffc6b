#pragma once
// The run config of `flexdem run`: its schema (the single source of truth for its keys;
// docs/config.md is generated from it) and its reading into a SceneSpec (scene/scene.hpp), which
// build_scene turns into a Model and a State.
#include "io/config.hpp"
#include "scene/scene.hpp"

namespace flexdem::app {

/// Schema of the run config (`flexdem run`).
cfg::Schema scene_schema();

/// Reads a validated config. Throws cfg::ConfigError for inconsistencies the schema cannot see
/// (e.g. a plane without a normal, two bodies of one name), naming the file and key.
SceneSpec read_scene(const cfg::Config& c);

}  // namespace flexdem::app
