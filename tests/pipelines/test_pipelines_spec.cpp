// The declarative-pipeline library (pipelines/spec/): suggestions, parameters, paths, value
// conversion and message formatting, without running the mimic command.
#include <gtest/gtest.h>

#include "pipelines/spec/build.hpp"
#include "pipelines/spec/messages.hpp"
#include "pipelines/spec/spec.hpp"
#include "pipelines/spec/suggest.hpp"

namespace mp = mimic::pipelines;

namespace {

mp::Spec parse(const std::string& text, const std::vector<std::string>& sets,
               mp::Diagnostics& diag) {
  return mp::parse_spec("/data/run/p.yaml", text, sets, diag);
}

std::string problems(const mp::Diagnostics& d) {
  std::string s;
  for (const mp::Problem& p : d.sorted()) s += p.str() + "\n";
  return s;
}

}  // namespace

TEST(Suggest, ClosestName) {
  EXPECT_EQ(mp::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(mp::edit_distance("num_buffers", "num-buffers"), 0u);  // '_' is '-'
  EXPECT_EQ(mp::edit_distance("vidoe", "video"), 1u);              // a swap is one edit
  EXPECT_EQ(mp::closest("videotestsrcc", {"audiotestsrc", "videotestsrc", "fakesink"}),
            "videotestsrc");
  EXPECT_EQ(mp::closest("zzzz", {"videotestsrc", "fakesink"}), "");
  EXPECT_EQ(mp::closest("abcd", {"abce", "abcf"}), "abce");  // ties: alphabetical
  EXPECT_EQ(mp::closest("el", {"n"}), "");                   // all letters differ
  EXPECT_EQ(mp::closest("tt", {"t"}), "t");
  EXPECT_EQ(mp::did_you_mean("qeue", {"queue", "tee"}), " (did you mean 'queue'?)");
}

TEST(Spec, DurationsAndPaths) {
  double s = 0;
  EXPECT_TRUE(mp::parse_duration("1.5s", s));
  EXPECT_DOUBLE_EQ(s, 1.5);
  EXPECT_TRUE(mp::parse_duration("250ms", s));
  EXPECT_DOUBLE_EQ(s, 0.25);
  EXPECT_TRUE(mp::parse_duration("2m", s));
  EXPECT_DOUBLE_EQ(s, 120);
  EXPECT_TRUE(mp::parse_duration("3", s));
  EXPECT_FALSE(mp::parse_duration("soon", s));
  EXPECT_FALSE(mp::parse_duration("-1s", s));
  EXPECT_EQ(mp::resolve_path("/a/b", "c/d.csv"), "/a/b/c/d.csv");
  EXPECT_EQ(mp::resolve_path("/a/b", "../d.csv"), "/a/d.csv");
  EXPECT_EQ(mp::resolve_path("/a/b", "/abs.csv"), "/abs.csv");
  EXPECT_EQ(mp::resolve_path("/a/b", "file:///x"), "file:///x");
  EXPECT_TRUE(mp::is_path_property("location"));
  EXPECT_TRUE(mp::is_path_property("model-file"));
  EXPECT_TRUE(mp::is_path_property("config-file-path"));
  EXPECT_FALSE(mp::is_path_property("pattern"));
}

TEST(Spec, PositionsAreOneBased) {
  const std::string t = "ab\ncd\n";
  EXPECT_EQ(mp::pos_at(t, 0).line, 1u);
  EXPECT_EQ(mp::pos_at(t, 0).column, 1u);
  EXPECT_EQ(mp::pos_at(t, 4).line, 2u);
  EXPECT_EQ(mp::pos_at(t, 4).column, 2u);
}

TEST(Spec, ParametersSubstituteEverywhere) {
  mp::Diagnostics d("/data/run/p.yaml");
  const mp::Spec s = parse(R"(name: ${n}
params:
  n: demo
  frames: 10
  label: "x-${frames}"
  out: {default: rec/out.csv, path: true}
pipeline:
  - element: videotestsrc
    name: ${nme}
    properties: {num-buffers: "${frames}", text: "$${frames} and ${label}", location: "${out}"}
)",
                           {"frames=3", "el=videotestsrc"}, d);
  // el and nme are not declared: reported; the rest substituted.
  EXPECT_EQ(problems(d),
            "--set el=videotestsrc: unknown parameter 'el'\n"
            "/data/run/p.yaml:9:11: undefined parameter 'nme'\n");
  EXPECT_EQ(s.name, "demo");
  ASSERT_EQ(s.elements.size(), 1u);
  EXPECT_EQ(s.elements[0].name, "videotestsrc0");  // the broken name is not used
  const auto& props = s.elements[0].properties;
  ASSERT_EQ(props.size(), 3u);
  EXPECT_EQ(props[0].items[0].value, "3");
  EXPECT_TRUE(props[0].items[0].from_cli);
  EXPECT_EQ(props[1].items[0].value, "${frames} and x-3");  // --set reaches dependent defaults
  EXPECT_FALSE(props[1].items[0].from_cli);
  EXPECT_EQ(props[2].items[0].value, "/data/run/rec/out.csv");  // relative to the file
}

TEST(Spec, PathParametersFromTheCommandLineAreRelativeToTheCurrentDirectory) {
  mp::Diagnostics d("/data/run/p.yaml");
  const mp::Spec s = parse(R"(params:
  out: {path: true}
pipeline:
  - element: filesink
    properties: {location: "${out}"}
)",
                           {"out=here.csv"}, d);
  EXPECT_TRUE(d.empty()) << problems(d);
  EXPECT_EQ(s.params[0].value.value(), mp::resolve_path(s.cwd, "here.csv"));
  EXPECT_EQ(s.elements[0].properties[0].items[0].value, mp::resolve_path(s.cwd, "here.csv"));
}

TEST(Spec, ChainsBranchesAndNames) {
  mp::Diagnostics d("/data/run/p.yaml");
  const mp::Spec s = parse(R"(pipeline:
  - element: videotestsrc
  - element: tee
    name: t
  - element: queue
  - element: fakesink
  - from: t.src_%u
  - element: queue
  - to: mux.sink_0
  - element: queue0
    name: mux
)",
                           {}, d);
  EXPECT_TRUE(d.empty()) << problems(d);
  ASSERT_EQ(s.elements.size(), 6u);
  // Generated names never clash with given ones... and follow GStreamer's factory+index.
  EXPECT_EQ(s.elements[0].name, "videotestsrc0");
  EXPECT_EQ(s.elements[2].name, "queue0");
  EXPECT_EQ(s.elements[4].name, "queue1");
  ASSERT_EQ(s.links.size(), 5u);
  EXPECT_EQ(s.links[3].src, 1u);  // t -> second queue
  EXPECT_EQ(s.links[3].src_pad, "src_%u");
  EXPECT_EQ(s.links[4].sink, 5u);  // -> mux
  EXPECT_EQ(s.links[4].sink_pad, "sink_0");
}

TEST(Spec, RestartPolicy) {
  mp::Diagnostics d("/data/run/p.yaml");
  const mp::Spec s = parse(
      "restart: {policy: on-error, max: 3, backoff: 200ms, max-backoff: 2s}\n"
      "launch: fakesrc ! fakesink\n",
      {}, d);
  EXPECT_TRUE(d.empty()) << problems(d);
  EXPECT_EQ(s.restart.policy, mp::Restart::Policy::OnError);
  EXPECT_EQ(s.restart.max, 3);
  EXPECT_DOUBLE_EQ(s.restart.backoff, 0.2);
  EXPECT_DOUBLE_EQ(s.restart.max_backoff, 2);
  ASSERT_TRUE(s.launch);
  EXPECT_EQ(s.launch->value, "fakesrc ! fakesink");
}

class Gst : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { mp::init_gstreamer(); }
};

TEST_F(Gst, ConvertsValuesToPropertyTypes) {
  GstElement* e = gst_element_factory_make("videotestsrc", nullptr);
  ASSERT_NE(e, nullptr);
  GObjectClass* k = G_OBJECT_GET_CLASS(e);
  GValue v = G_VALUE_INIT;
  std::string why;
  EXPECT_TRUE(
      mp::convert_value(g_object_class_find_property(k, "pattern"), {"18"}, false, &v, why));
  EXPECT_EQ(g_value_get_enum(&v), 18);  // an enum by number
  g_value_unset(&v);
  EXPECT_TRUE(
      mp::convert_value(g_object_class_find_property(k, "num-buffers"), {"0x10"}, false, &v, why));
  EXPECT_EQ(g_value_get_int(&v), 16);
  g_value_unset(&v);
  EXPECT_FALSE(
      mp::convert_value(g_object_class_find_property(k, "num-buffers"), {"1", "2"}, true, &v, why));
  EXPECT_EQ(why, "expects a single value, not a list");
  g_value_unset(&v);
  gst_object_unref(e);

  GstElement* sink = gst_element_factory_make("fakesink", nullptr);
  GParamSpec* ps = g_object_class_find_property(G_OBJECT_GET_CLASS(sink), "ts-offset");
  EXPECT_TRUE(mp::convert_value(ps, {"-5"}, false, &v, why));
  EXPECT_EQ(g_value_get_int64(&v), -5);
  g_value_unset(&v);
  gst_object_unref(sink);

  // Flags: a list or a+b.
  GstElement* play = gst_element_factory_make("playbin", nullptr);
  if (play) {
    ps = g_object_class_find_property(G_OBJECT_GET_CLASS(play), "flags");
    EXPECT_TRUE(mp::convert_value(ps, {"video", "audio"}, true, &v, why)) << why;
    const guint list = g_value_get_flags(&v);
    g_value_unset(&v);
    EXPECT_TRUE(mp::convert_value(ps, {"video+audio"}, false, &v, why)) << why;
    EXPECT_EQ(g_value_get_flags(&v), list);
    EXPECT_EQ(list, 3u);
    g_value_unset(&v);
    EXPECT_FALSE(mp::convert_value(ps, {"vidoe"}, true, &v, why));
    EXPECT_EQ(why, "'vidoe' is not a valid value (did you mean 'video'?)");
    g_value_unset(&v);
    gst_object_unref(play);
  }
}

TEST_F(Gst, FormatsMessages) {
  EXPECT_EQ(mp::format_clock(GST_SECOND * 3723 + GST_MSECOND * 45), "1:02:03.045");
  EXPECT_EQ(mp::format_clock(GST_CLOCK_TIME_NONE), "-:--:--.---");
  GstStructure* s =
      gst_structure_new("ipca-classification", "label", G_TYPE_STRING, "wave", "distance",
                        G_TYPE_DOUBLE, 0.123456, "running-time", G_TYPE_UINT64, GST_SECOND, "note",
                        G_TYPE_STRING, "two words", "grew", G_TYPE_BOOLEAN, TRUE, nullptr);
  EXPECT_EQ(mp::format_structure(s),
            "ipca-classification label=wave distance=0.1235 note=\"two words\" grew=true");
  EXPECT_EQ(mp::message_time(s), GST_SECOND);
  gst_structure_free(s);
  EXPECT_EQ(mp::clean_debug("../plugins/elements/gstfilesrc.c(553): gst_file_src_start (): "
                            "/GstPipeline:p/GstFileSrc:filesrc0:\nNo such file \"x\""),
            "No such file \"x\"");
  EXPECT_EQ(mp::clean_debug("../plugins/elements/gstidentity.c(847): gst_identity_transform_ip "
                            "(): /GstPipeline:err/GstIdentity:boom"),
            "");
  EXPECT_EQ(mp::clean_debug("plain words"), "plain words");
}

// `when:` on a branch selects it by a parameter; `choices:` limits a parameter's values.
TEST(Spec, BranchesSelectedByAParameter) {
  const std::string text = R"(params:
  sink: {default: file, choices: [file, robot]}
pipeline:
  - element: fakesrc
  - element: tee
    name: t
branches:
  - from: t
    when: "${sink} == file"
    chain: [{element: queue, name: qf}, {element: filesink, name: f}]
  - from: t
    when: "${sink} != file"
    chain: [{element: queue, name: qr}, {element: fakesink, name: r}]
)";
  auto names = [](const mp::Spec& s) {
    std::string out;
    for (const auto& e : s.elements) out += e.name + " ";
    return out;
  };
  {
    mp::Diagnostics d("/data/run/p.yaml");
    const mp::Spec s = parse(text, {}, d);
    EXPECT_EQ(problems(d), "");
    EXPECT_EQ(names(s), "fakesrc0 t qf f ");
  }
  {
    mp::Diagnostics d("/data/run/p.yaml");
    const mp::Spec s = parse(text, {"sink=robot"}, d);
    EXPECT_EQ(problems(d), "");
    EXPECT_EQ(names(s), "fakesrc0 t qr r ");
  }
  {
    mp::Diagnostics d("/data/run/p.yaml");
    parse(text, {"sink=robto"}, d);
    EXPECT_EQ(problems(d),
              "--set sink=robto: parameter 'sink' is one of: file, robot (did you "
              "mean 'robot'?)\n");
  }
}

TEST(Spec, BadConditionsAndChoices) {
  mp::Diagnostics d("/data/run/p.yaml");
  parse(R"(params:
  a: {default: x, choices: [y, z]}
  b: {default: y, choices: []}
pipeline:
  - element: fakesrc
  - element: tee
    name: t
branches:
  - from: t
    when: "${a} = y"
    chain: [{element: queue}, {element: fakesink}]
)",
        {}, d);
  EXPECT_EQ(problems(d),
            "/data/run/p.yaml:2:16: parameter 'a': its default 'x' is not one of: y, z\n"
            "/data/run/p.yaml:3:28: parameter 'b': 'choices' must be a non-empty list of values\n"
            "/data/run/p.yaml:10:11: 'when' must be 'A == B' or 'A != B' (e.g. \"${sink} == "
            "robot\"), not 'x = y'\n");
}
