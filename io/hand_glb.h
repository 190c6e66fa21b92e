#pragma once
// The personalized hand as a rigged binary glTF (.glb): what a game engine, a WebXR hand renderer
// or a 3D tool loads in place of the generic template (docs/io.md, "Rigged hand (glb)").
//
// The layout is the template's own (the WebXR generic-hand layout): one skinned mesh and the 25
// joints as untransformed-parent, childless nodes named as in the WebXR Hand Input spec. So a
// renderer that drives the generic hand with XRJointPose's drives this one too, and
// HandModel::load_glb reads it back (as a right hand, as it reads any glb).
#include <string>

#include <Eigen/Core>

#include "model/hand_model.h"

namespace glove {

// The glb's bytes for shape β (K entries) of `model`, in the bind (rest) pose:
//  - mesh: Υ(rest, β), the subdivided surface Glove fits (4630 vertices for the right hand), with
//    outward normals and, when the template has them, its texture coordinates (TEXCOORD_0:
//    its per-corner UVs subdivided linearly, a vertex written once more for each further UV it
//    has on a seam, after the 4630 in order); skin weights are the subdivision stencil applied to
//    the template's, cut to the four largest per vertex and renormalized (glTF's JOINTS_0 /
//    WEIGHTS_0);
//  - joints: at L(β), each oriented as the template's joint frame turned by the least rotation
//    that takes the template's bone direction to the shaped one (identity at β_mean);
//  - inverse bind matrices: the inverses of those joint frames;
//  - asset.extras.glove: K, β, handedness and the template's source.
// Metres, the wrist joint where the template's glb has it. Throws glove::Error for a β of the wrong
// length or with a non-finite entry, and for a shape so degenerate that the file would hold NaN.
std::string hand_glb(const HandModel& model, const Eigen::VectorXd& beta);

// hand_glb written to `path` atomically (io/file.h: a failed write leaves no file behind).
void write_hand_glb(const std::string& path, const HandModel& model, const Eigen::VectorXd& beta);

}  // namespace glove
