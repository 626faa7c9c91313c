// chainshift view's control panel: see panel.h.
#include "panel.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace chainshift::view {

namespace {

const char* const kIkModes[] = {"auto", "on", "off"};
const char* const kSolvers[] = {"FABRIK", "CCD", "Jacobian"};
const char* const kAnchors[] = {"auto", "relative", "world", "floor", "contact"};
const char* const kFloors[] = {"auto", "world", "clip"};

// A combo over an enum whose values are 0..n-1 in the order of `names`.
template <class Enum, size_t N>
bool enum_combo(const char* label, Enum& value, const char* const (&names)[N]) {
  int v = static_cast<int>(value);
  if (!ImGui::Combo(label, &v, names, static_cast<int>(N))) return false;
  value = static_cast<Enum>(v);
  return true;
}

// A text field over a std::string (no imgui_stdlib needed).
bool path_field(const char* label, std::string& path) {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer), "%s", path.c_str());
  if (!ImGui::InputText(label, buffer, sizeof(buffer))) return false;
  path = buffer;
  return true;
}

// The settings of one chain (or the defaults): true when one changed.
bool chain_controls(ChainSettings& c) {
  bool changed = false;
  changed |= enum_combo("IK", c.ik, kIkModes);
  changed |= enum_combo("solver", c.solver, kSolvers);
  changed |= ImGui::SliderInt("iterations", &c.iterations, 1, 64);
  changed |= ImGui::SliderFloat("tolerance", &c.tolerance, 1e-6f, 1e-2f, "%.1e", ImGuiSliderFlags_Logarithmic);
  c.tolerance = std::max(c.tolerance, 1e-7f);
  changed |= ImGui::SliderFloat("d (scaling blend)", &c.d, 0.0f, 1.0f, "%.2f");
  changed |= enum_combo("anchor", c.anchor, kAnchors);
  changed |= ImGui::Checkbox("planting", &c.plant);
  ImGui::SameLine();
  changed |= ImGui::Checkbox("toes on the floor", &c.toe_floor);
  changed |= ImGui::SliderInt("blend frames", &c.blend_frames, 0, 30);
  return changed;
}

// Drag-and-drop in the mapping table: the payload is a PairDrag.
constexpr const char* kPairPayload = "chainshift.pair";

void pair_drag_source(const PairDrag& drag, const char* label) {
  if (!ImGui::BeginDragDropSource()) return;
  ImGui::SetDragDropPayload(kPairPayload, &drag, sizeof(drag));
  ImGui::TextUnformatted(label);
  ImGui::EndDragDropSource();
}

// The last item as a drop target for target chain `onto_target` (-1: the "unpaired" zone).
void pair_drop_target(Session& session, int onto_target, PanelResult& r) {
  if (!ImGui::BeginDragDropTarget()) return;
  if (const ImGuiPayload* payload = ImGui::AcceptDragDropPayload(kPairPayload)) {
    PairDrag drag;
    std::memcpy(&drag, payload->Data, sizeof(drag));
    if (session.drop_pair(drag, onto_target)) r.retarget = true;
  }
  ImGui::EndDragDropTarget();
}

// The source chains as chips to drag onto a target chain's row, and the "unpaired" chip: dragged
// onto a row it clears that pair; a row dropped on it is cleared.
void source_chips(Session& session, PanelResult& r) {
  const auto& chains = session.source_rig().armature.chains;
  const ImGuiStyle& style = ImGui::GetStyle();
  const float right = ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x;
  ImGui::TextDisabled("drag a source chain onto a row:");
  for (int c = -1; c < static_cast<int>(chains.size()); ++c) {
    const char* label = c < 0 ? "(unpaired)" : chains[static_cast<size_t>(c)].name.c_str();
    const float width = ImGui::CalcTextSize(label).x + 2.0f * style.FramePadding.x;
    if (c >= 0 && ImGui::GetItemRectMax().x + style.ItemSpacing.x + width < right) ImGui::SameLine();
    ImGui::PushID(c);
    ImGui::SmallButton(label);
    ImGui::PopID();
    pair_drag_source(PairDrag{c, -1}, label);
    if (c < 0) pair_drop_target(session, -1, r);
  }
}

void matching_section(Session& session, ViewControls& controls, PanelResult& r) {
  MatchWeights& w = session.weights;
  bool weights = false;
  weights |= ImGui::SliderFloat("root", &w.root, 0.0f, 4.0f, "%.2f");
  weights |= ImGui::SliderFloat("end", &w.end, 0.0f, 4.0f, "%.2f");
  weights |= ImGui::SliderFloat("dir", &w.dir, 0.0f, 4.0f, "%.2f");
  weights |= ImGui::SliderFloat("median", &w.median, 0.0f, 4.0f, "%.2f");
  weights |= ImGui::SliderFloat("length", &w.length, 0.0f, 4.0f, "%.2f");
  weights |= ImGui::SliderFloat("name", &w.name, 0.0f, 2.0f, "%.2f");
  weights |= ImGui::SliderFloat("min score", &w.min_score, 0.0f, 6.0f, "%.2f");
  if (ImGui::Button("Re-match")) weights = true;
  ImGui::SameLine();
  ImGui::SetNextItemWidth(90.0f);
  ImGui::SliderFloat("low confidence", &controls.low_confidence, -1.0f, 2.0f, "%.2f");
  if (weights) r.rematch = r.retarget = true;

  const Rig& s = session.source_rig();
  const Rig& t = session.target_rig();
  const RetargetPlan& plan = session.work().plan;
  source_chips(session, r);
  const ImGuiTableFlags flags = ImGuiTableFlags_Borders | ImGuiTableFlags_RowBg | ImGuiTableFlags_ScrollY | ImGuiTableFlags_SizingFixedFit;
  if (!ImGui::BeginTable("pairs", 5, flags, ImVec2(0.0f, 260.0f))) return;
  ImGui::TableSetupScrollFreeze(0, 1);
  ImGui::TableSetupColumn("target chain");
  ImGui::TableSetupColumn("source chain", ImGuiTableColumnFlags_WidthStretch);
  ImGui::TableSetupColumn("score");
  ImGui::TableSetupColumn("conf");
  ImGui::TableSetupColumn("IK");
  ImGui::TableHeadersRow();
  for (ChainPair& p : session.mapping.pairs) {
    const std::string& name = t.armature.chains[static_cast<size_t>(p.target_chain)].name;
    ImGui::PushID(p.target_chain);
    ImGui::TableNextRow();
    const bool low = p.source_chain >= 0 && p.confidence < controls.low_confidence;
    if (low) ImGui::TableSetBgColor(ImGuiTableBgTarget_RowBg0, p.confidence < 0 ? IM_COL32(150, 40, 40, 200) : IM_COL32(130, 100, 20, 200));
    ImGui::TableNextColumn();
    const char* current = p.source_chain >= 0 ? s.armature.chains[static_cast<size_t>(p.source_chain)].name.c_str() : "-";
    // The whole row takes drops; dragged by its name, it carries its source chain.
    ImGui::Selectable(name.c_str(), false, ImGuiSelectableFlags_SpanAllColumns | ImGuiSelectableFlags_AllowItemOverlap);
    pair_drag_source(PairDrag{p.source_chain, p.target_chain}, current);
    pair_drop_target(session, p.target_chain, r);
    ImGui::TableNextColumn();
    ImGui::SetNextItemWidth(-1.0f);
    if (ImGui::BeginCombo("##source", current)) {
      if (ImGui::Selectable("-", p.source_chain < 0)) session.set_pair(p.target_chain, -1), r.retarget = true;
      for (size_t c = 0; c < s.armature.chains.size(); ++c)
        if (ImGui::Selectable(s.armature.chains[c].name.c_str(), p.source_chain == static_cast<int>(c)))
          session.set_pair(p.target_chain, static_cast<int>(c)), r.retarget = true;
      ImGui::EndCombo();
    }
    ImGui::TableNextColumn();
    ImGui::Text("%.2f", p.score);
    ImGui::TableNextColumn();
    if (p.source_chain >= 0) ImGui::Text("%.2f", p.confidence);
    ImGui::TableNextColumn();
    // IK on/off as it applies (the plan's resolved flag); ticking sets the chain's ik on or off.
    const auto ik = std::find_if(plan.ik_chains.begin(), plan.ik_chains.end(), [&](const RetargetPlan::IkChain& c) { return c.name == name; });
    if (ik != plan.ik_chains.end()) {
      bool solve = ik->solve;
      if (ImGui::Checkbox("##ik", &solve)) {
        session.edit_chain(p.target_chain).ik = solve ? IkMode::kOn : IkMode::kOff;
        r.retarget = true;
      }
    }
    ImGui::PopID();
  }
  ImGui::EndTable();
}

}  // namespace

PanelResult draw_panel(Session& session, ViewControls& controls, float x, float width, float height) {
  PanelResult r;
  ImGui::SetNextWindowPos(ImVec2(x, 0.0f));
  ImGui::SetNextWindowSize(ImVec2(width, height));
  ImGui::Begin("chainshift view", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  ImGui::PushItemWidth(-110.0f);
  const Character& source = session.source();
  const int frames = session.result().frames;
  ImGui::Text("%.1f ms a frame, retarget %.1f ms", controls.frame_ms, controls.retarget_ms);

  // Playback.
  if (ImGui::Button(controls.playing ? "Pause" : "Play")) controls.playing = !controls.playing;
  ImGui::SameLine();
  if (ImGui::SliderInt("frame", &controls.frame, 0, std::max(0, frames - 1))) {
    controls.playing = false;
    const auto& times = session.work().frames.times;
    if (!times.empty()) controls.time = times[static_cast<size_t>(std::clamp(controls.frame, 0, frames - 1))] - times.front();
  }
  ImGui::SliderFloat("speed", &controls.speed, 0.05f, 2.0f, "%.2fx");
  if (source.clips.size() > 1) {
    const char* current = source.clips[static_cast<size_t>(session.clip)].name.c_str();
    if (ImGui::BeginCombo("clip", current)) {
      for (size_t c = 0; c < source.clips.size(); ++c)
        if (ImGui::Selectable(source.clips[c].name.c_str(), session.clip == static_cast<int>(c))) {
          session.clip = static_cast<int>(c);
          controls.frame = 0;
          controls.time = 0.0;
          r.retarget = true;
        }
      ImGui::EndCombo();
    }
  }

  // View.
  ImGui::Checkbox("meshes", &controls.meshes);
  ImGui::SameLine();
  ImGui::Checkbox("bone sticks", &controls.sticks);
  ImGui::SameLine();
  ImGui::Checkbox("IK markers", &controls.markers);
  ImGui::SliderFloat("yaw", &controls.yaw, -180.0f, 180.0f, "%.0f deg");
  ImGui::SliderFloat("pitch", &controls.pitch, -85.0f, 85.0f, "%.0f deg");
  ImGui::SliderFloat("zoom", &controls.zoom, 0.1f, 10.0f, "%.2f", ImGuiSliderFlags_Logarithmic);

  if (ImGui::CollapsingHeader("Matching", ImGuiTreeNodeFlags_DefaultOpen)) matching_section(session, controls, r);

  if (ImGui::CollapsingHeader("IK and scaling")) {
    const auto& chains = session.target_rig().armature.chains;
    const char* current = controls.chain < 0 ? "(defaults)" : chains[static_cast<size_t>(controls.chain)].name.c_str();
    if (ImGui::BeginCombo("chain", current)) {
      if (ImGui::Selectable("(defaults)", controls.chain < 0)) controls.chain = -1;
      for (size_t c = 0; c < chains.size(); ++c)
        if (ImGui::Selectable(chains[c].name.c_str(), controls.chain == static_cast<int>(c))) controls.chain = static_cast<int>(c);
      ImGui::EndCombo();
    }
    if (controls.chain < 0) {
      ImGui::TextDisabled("chains without their own entry follow these");
      r.retarget |= chain_controls(session.settings.defaults);
    } else {
      const bool own = session.settings.chains.count(chains[static_cast<size_t>(controls.chain)].name) > 0;
      ChainSettings edited = session.chain_settings(controls.chain);
      if (chain_controls(edited)) {
        session.edit_chain(controls.chain) = edited;
        r.retarget = true;
      }
      if (own && ImGui::Button("Follow the defaults")) {
        session.settings.chains.erase(chains[static_cast<size_t>(controls.chain)].name);
        r.retarget = true;
      }
    }
    bool all_plant = session.settings.defaults.plant;
    for (const auto& [name, c] : session.settings.chains) all_plant = all_plant && c.plant;
    if (ImGui::Checkbox("planting on every chain", &all_plant)) {
      session.settings.defaults.plant = all_plant;
      for (auto& [name, c] : session.settings.chains) c.plant = all_plant;
      r.retarget = true;
    }
  }

  if (ImGui::CollapsingHeader("Root motion")) {
    RootMotionSettings& root = session.settings.root;
    r.retarget |= ImGui::SliderFloat("horizontal scale", &root.horizontal_scale, 0.0f, 3.0f, "%.2f");
    r.retarget |= ImGui::SliderFloat("vertical scale", &root.vertical_scale, 0.0f, 3.0f, "%.2f");
    r.retarget |= ImGui::Checkbox("in place", &root.in_place);
    ImGui::SameLine();
    r.retarget |= ImGui::Checkbox("foot contact", &root.foot_contact);
    r.retarget |= ImGui::Checkbox("planted feet carry the body", &root.follow_plants);
    ImGui::SameLine();
    r.retarget |= ImGui::Checkbox("level hips", &root.level_hips);
    r.retarget |= enum_combo("floor", root.floor, kFloors);
  }

  if (ImGui::CollapsingHeader("Save and bake", ImGuiTreeNodeFlags_DefaultOpen)) {
    path_field("##mapping", controls.mapping_path);
    ImGui::SameLine();
    r.save_mapping = ImGui::Button("Save mapping");
    path_field("##settings", controls.settings_path);
    ImGui::SameLine();
    r.save_settings = ImGui::Button("Save settings");
    path_field("##bake", controls.bake_path);
    ImGui::SameLine();
    r.bake = ImGui::Button("Bake clip");
    if (source.clips.size() > 1) {
      ImGui::SameLine();
      r.bake_all = ImGui::Button("all clips");
    }
    if (!controls.status.empty()) ImGui::TextWrapped("%s", controls.status.c_str());
  }
  ImGui::PopItemWidth();
  ImGui::End();
  return r;
}

}  // namespace chainshift::view
