// The elements of the mimic plugin carry one set of metadata conventions (issue #14 item 8), as
// gst-inspect-1.0 shows them and as GStreamer's klass design (docs/design/draft-klass.md) and its
// GST_ELEMENT_FACTORY_KLASS_* constants define them:
//   - the same author, the project's;
//   - a klass made only of GStreamer's keywords: first what the element does (Source, Sink,
//     Filter, Codec, Converter), then how (Analyzer, Encoder, Parser, Generator, Editor,
//     Hardware for an element driving devices) and what it works on: Video when a pad carries
//     only video, never Video when no pad carries video, Metadata otherwise (marker streams,
//     behaviour sequences, CSV);
//   - a GType named Gst + the element's name in CamelCase, as every GStreamer plugin does;
//   - a long name and a one-sentence description;
//   - a section in docs/elements.md that opens with that klass.
// The list of elements is spelled out here, so that a new element must be added to it.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "element_test_support.hpp"

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, sep);) out.push_back(x);
  return out;
}

std::string metadata(GstElementFactory* f, const char* key) {
  const gchar* v = gst_element_factory_get_metadata(f, key);
  return v ? v : "";
}

// Whether the pad templates' caps carry video: every structure, some, or none.
enum class Video { only, some, none };

Video video_of(GstElementFactory* f) {
  bool any_video = false, any_other = false, some_pad_only_video = false;
  for (const GList* l = gst_element_factory_get_static_pad_templates(f); l; l = l->next) {
    auto* t = static_cast<GstStaticPadTemplate*>(l->data);
    GstCaps* caps = gst_static_caps_get(&t->static_caps);
    bool pad_video = false, pad_other = false;
    for (guint i = 0; i < gst_caps_get_size(caps); ++i) {
      const std::string name = gst_structure_get_name(gst_caps_get_structure(caps, i));
      (name.rfind("video/", 0) == 0 ? pad_video : pad_other) = true;
    }
    gst_caps_unref(caps);
    any_video |= pad_video;
    any_other |= pad_other;
    some_pad_only_video |= pad_video && !pad_other;
  }
  (void)any_other;
  return some_pad_only_video ? Video::only : any_video ? Video::some : Video::none;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(ElementMetadata, EveryElementFollowsTheSameConventions) {
  mimic_test::init_gst();
  // factory name -> its GType.
  const std::map<std::string, std::string> types = {{"humanoidsrc", "GstHumanoidSrc"},
                                                    {"markertrack", "GstMarkerTrack"},
                                                    {"seqbuffer", "GstSeqBuffer"},
                                                    {"ipca", "GstIpca"},
                                                    {"lda-synth", "GstLdaSynth"},
                                                    {"skeletonrender", "GstSkeletonRender"},
                                                    {"markerenc", "GstMarkerEnc"},
                                                    {"markerparse", "GstMarkerParse"},
                                                    {"servosink", "GstServoSink"},
                                                    {"decisionenc", "GstDecisionEnc"},
                                                    {"behaviouroverlay", "GstBehaviourOverlay"}};
  // GStreamer's klass keywords (draft-klass.md and the GST_ELEMENT_FACTORY_KLASS_* constants).
  const std::set<std::string> functions = {"Source", "Sink", "Filter", "Codec", "Converter"};
  const std::set<std::string> hows = {
      "Analyzer",  "Encoder", "Decoder",   "Parser", "Muxer",    "Demuxer",   "Effect",
      "Generator", "Editor",  "Formatter", "Mixer",  "Hardware", "Payloader", "Depayloader"};
  const std::set<std::string> media = {"Video", "Audio", "Image", "Text", "Metadata", "Subtitle"};

  const std::string docs = slurp(std::filesystem::path(MIMIC_SOURCE_DIR) / "docs/elements.md");
  GList* features = gst_registry_get_feature_list_by_plugin(gst_registry_get(), "mimic");
  ASSERT_NE(features, nullptr) << "the mimic plugin is not in the registry";
  std::set<std::string> seen;
  for (GList* l = features; l; l = l->next) {
    if (!GST_IS_ELEMENT_FACTORY(l->data)) continue;
    auto* f = GST_ELEMENT_FACTORY(gst_plugin_feature_load(GST_PLUGIN_FEATURE(l->data)));
    ASSERT_NE(f, nullptr);
    const std::string name = GST_OBJECT_NAME(f);
    seen.insert(name);
    SCOPED_TRACE(name);
    const auto type = types.find(name);
    ASSERT_NE(type, types.end()) << "an element not in this test's list";
    EXPECT_EQ(g_type_name(gst_element_factory_get_element_type(f)), type->second);

    EXPECT_EQ(metadata(f, GST_ELEMENT_METADATA_AUTHOR), "The mimic project");
    const std::string longname = metadata(f, GST_ELEMENT_METADATA_LONGNAME);
    const std::string description = metadata(f, GST_ELEMENT_METADATA_DESCRIPTION);
    EXPECT_FALSE(longname.empty());
    EXPECT_GE(description.size(), 40u) << description;
    EXPECT_NE(description.back(), '.') << "gst-inspect descriptions carry no full stop";

    const std::string klass = metadata(f, GST_ELEMENT_METADATA_KLASS);
    const auto words = split(klass, '/');
    ASSERT_GE(words.size(), 2u) << klass;
    EXPECT_TRUE(functions.count(words[0])) << klass << ": first what it does";
    std::size_t n_media = 0;
    for (std::size_t i = 1; i < words.size(); ++i) {
      const bool how = hows.count(words[i]) > 0, medium = media.count(words[i]) > 0;
      EXPECT_TRUE(how || medium) << klass << ": '" << words[i] << "' is not a klass keyword";
      n_media += medium;
    }
    EXPECT_EQ(n_media, 1u) << klass << ": one medium (Video or Metadata)";
    const bool says_video = klass.find("Video") != std::string::npos;
    switch (video_of(f)) {
      case Video::only:
        EXPECT_TRUE(says_video) << klass << ": a pad carries only video";
        break;
      case Video::none:
        EXPECT_FALSE(says_video) << klass << ": no pad carries video";
        EXPECT_NE(klass.find("Metadata"), std::string::npos) << klass;
        break;
      case Video::some:
        break;
    }

    // docs/elements.md: the element's section opens with its klass.
    const std::size_t at = docs.find("\n## " + name + "\n");
    ASSERT_NE(at, std::string::npos) << "no section in docs/elements.md";
    const std::size_t text = docs.find_first_not_of('\n', at + 4 + name.size() + 1);
    EXPECT_EQ(docs.compare(text, klass.size() + 2, "`" + klass + "`"), 0)
        << "docs/elements.md's section does not open with `" << klass
        << "`: " << docs.substr(text, 60);
    gst_object_unref(f);
  }
  gst_plugin_feature_list_free(features);
  EXPECT_EQ(seen.size(), types.size()) << "an element of this test's list is not registered";
}
