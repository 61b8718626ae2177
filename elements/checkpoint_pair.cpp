#include "elements/checkpoint_pair.hpp"

namespace mimic::gst {

GstEvent* checkpoint_event(const CheckpointNotice& c) {
  return gst_event_new_custom(
      GST_EVENT_CUSTOM_DOWNSTREAM,
      gst_structure_new(kCheckpointEvent, "leader", G_TYPE_STRING, c.leader.c_str(), "generation",
                        G_TYPE_UINT64, guint64(c.id.generation), "lineage", G_TYPE_UINT64,
                        guint64(c.id.lineage), nullptr));
}

std::optional<CheckpointNotice> parse_checkpoint_event(GstEvent* event) {
  if (GST_EVENT_TYPE(event) != GST_EVENT_CUSTOM_DOWNSTREAM) return std::nullopt;
  const GstStructure* s = gst_event_get_structure(event);
  if (!s || !gst_structure_has_name(s, kCheckpointEvent)) return std::nullopt;
  const char* leader = gst_structure_get_string(s, "leader");
  guint64 g = 0, l = 0;
  if (!leader || !gst_structure_get_uint64(s, "generation", &g) ||
      !gst_structure_get_uint64(s, "lineage", &l))
    return std::nullopt;
  return CheckpointNotice{leader, {g, l}};
}

}  // namespace mimic::gst
