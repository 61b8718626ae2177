// ipca's model and lda-synth's state saved as a pair of checkpoints (base/checkpoint.hpp;
// docs/elements.md, "ipca" and "lda-synth"): ipca's model leads, lda-synth's state follows.
//   "mimic-checkpoint-follower": an upstream custom query lda-synth sends at start with field
//     follower (string, its state file, absolute). ipca answers it (when it saves its model) with
//     leader (string, its model file, absolute) and, from its next start on, names the follower
//     in its model's PAIR record and announces each checkpoint.
//   "mimic-checkpoint": a serialized downstream custom event ipca sends after the sequences a
//     checkpoint of its model holds (before the next sequence, or before EOS): fields leader
//     (string), generation and lineage (guint64). lda-synth saves its state as that checkpoint.
#pragma once

#include <gst/gst.h>

#include <optional>
#include <string>

#include "base/container.hpp"

namespace mimic::gst {

inline constexpr const char* kCheckpointFollowerQuery = "mimic-checkpoint-follower";
inline constexpr const char* kCheckpointEvent = "mimic-checkpoint";

struct CheckpointNotice {
  std::string leader;
  CheckpointId id;
};
GstEvent* checkpoint_event(const CheckpointNotice& c);
// nullopt when `event` is not a "mimic-checkpoint" event.
std::optional<CheckpointNotice> parse_checkpoint_event(GstEvent* event);

}  // namespace mimic::gst
