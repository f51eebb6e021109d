// sg-run --fake-rig: the virtual cell without network namespaces. Aravis's in-process "Fake"
// interface provides the cameras (camera-name=Fake_1); the rig scene (lib/render/rig_scene.h)
// draws into each frame as it leaves aravissrc. Only built with Aravis.
#pragma once

#include <gst/gst.h>

#include <memory>
#include <string>

#include "render/rig_scene.h"

namespace sg {

class InProcessRig {
 public:
  // Before gst_parse_launch: makes Aravis offer its Fake interface.
  static void EnableFakeInterface();
  // The fake cameras exist once aravissrc has started (PLAYING): attaches the scene's drawing to
  // each aravissrc with a Fake camera (a name containing "right" is the right camera). False
  // and *error for bad rig options or no such aravissrc.
  bool Attach(GstBin* pipeline, const RigSceneOptions& options, std::string* error);
  int cameras() const { return attached_; }

 private:
  struct Cam {
    RigScene* scene;
    int index;
  };
  static GstPadProbeReturn Draw(GstPad*, GstPadProbeInfo* info, gpointer data);

  std::unique_ptr<RigScene> scene_;
  Cam cams_[2] = {};
  int attached_ = 0;
};

}  // namespace sg
