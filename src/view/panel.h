// chainshift view's control panel (Dear ImGui): playback, camera, matching (weights, the pair table
// with confidences, pick-list and drag-and-drop edits), IK and scaling per chain, root motion, save and bake. It edits
// the Session's structures directly and says what changed; the window re-runs the retarget on the
// next frame.
#pragma once

#include <string>

#include "session.h"

namespace chainshift::view {

// What the window shows, besides the Session.
struct ViewControls {
  bool playing = true;
  int frame = 0;
  float speed = 1.0f;       // interactive playback rate
  double time = 0.0;        // seconds into the clip (interactive playback)
  bool sticks = false, meshes = true, markers = true;
  float yaw = 35.0f, pitch = 10.0f, zoom = 1.0f;  // degrees; distance factor
  float low_confidence = 0.1f;  // pairs whose confidence is below are highlighted
  int chain = -1;               // the chain the IK section edits (-1: the defaults)
  std::string mapping_path = "view_mapping.json", settings_path = "view_settings.json", bake_path = "view_baked.glb";
  std::string status;           // the last save/bake/error line
  double retarget_ms = 0.0, frame_ms = 0.0;
};

struct PanelResult {
  bool retarget = false;  // the mapping or the settings changed
  bool rematch = false;   // the weights changed or Re-match was pressed
  bool save_mapping = false, save_settings = false, bake = false, bake_all = false;
};

// The panel as an ImGui window at x..x+width, full height. Needs an ImGui frame.
PanelResult draw_panel(Session& session, ViewControls& controls, float x, float width, float height);

}  // namespace chainshift::view
