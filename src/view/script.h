// `chainshift view --script FILE`: UI actions, one a line, run by the window in order, so a test or
// a benchmark drives the same state a user does (no display needed beyond Xvfb). '#' starts a
// comment; blank lines are skipped.
//
//   set POINTER VALUE      a settings key by JSON pointer, VALUE as JSON: set /defaults/d 0.5,
//                          set /chains/leg.L/ik "off", set /root_motion/in_place true
//   weights W              match weights as --weights takes them (root=..,end=..,...), then re-match
//   rematch                the mapping from the current weights
//   pair TARGET SOURCE     target chain TARGET takes source chain SOURCE (- for none): the pick-list
//   drop SOURCE TARGET     the drag-and-drop of source chain SOURCE's chip (- the "unpaired" chip)
//                          onto target chain TARGET's row in the mapping table
//   drop-row FROM ONTO     the drag of row FROM (it carries its source chain) onto row ONTO, or
//                          onto the "unpaired" chip (ONTO: unpaired), which clears row FROM
//   clip NAME              the source clip to play
//   play | pause           playback (in a script each drawn frame is the next clip frame)
//   frame N                scrub to clip frame N
//   advance N              draw N frames
//   sticks on|off          bone sticks over the meshes
//   orbit YAW PITCH        camera angles in degrees (yaw 0: from the front)
//   zoom F                 camera distance factor (1: the character fits the view)
//   resize W H             the window to W x H pixels (32 to 2048 each), as a user's drag of its
//                          border does: the swapchain and the views are made again for that size
//   screenshot PATH [viewport]  the window as a PNG after the next frame (viewport: the 3D views only)
//   save-mapping PATH | save-settings PATH | bake PATH | bake-all PATH   as the buttons do
//   bench N                draw N frames and print the frame rate and where a frame goes (playing
//                          or paused as it is: `play` first to time a frame whose views change)
//   quit
#pragma once

#include <string>
#include <vector>

#include "chainshift/error.h"

namespace chainshift::view {

struct ScriptAction {
  int line = 0;  // 1-based, for messages
  std::string verb;
  std::vector<std::string> args;  // `set`: {pointer, value text}
};

// Reads and checks the script (verbs, argument counts, numbers). Errors name the file and line.
Result<std::vector<ScriptAction>> read_script(const std::string& path);
Result<std::vector<ScriptAction>> parse_script(const std::string& name, const std::string& text);

}  // namespace chainshift::view
