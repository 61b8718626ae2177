#include <gtest/gtest.h>

#include "base/error.hpp"
#include "core/markers.hpp"

using namespace mimic;

TEST(Layout, CanonicalStringsRoundTrip) {
  Layout l({"head", "neck", "rhand"}, 2, {{0, 1}, {1, 2}});
  EXPECT_EQ(l.names_string(), "head,neck,rhand");
  EXPECT_EQ(l.bones_string(), "head-neck,neck-rhand");
  EXPECT_EQ(l.rows(), 6u);
  EXPECT_EQ(Layout::from_strings(l.names_string(), 2, l.bones_string()), l);
}

TEST(Layout, RefusesBadInput) {
  EXPECT_THROW(Layout({"a", "a"}, 2), Error);
  EXPECT_THROW(Layout({"a b"}, 2), Error);
  EXPECT_THROW(Layout({"a"}, 4), Error);
  EXPECT_THROW(Layout({"a", "b"}, 2, {{0, 2}}), Error);
  EXPECT_THROW(Layout({"a", "b"}, 2, {{1, 1}}), Error);
  EXPECT_THROW(Layout::from_strings("a,b", 2, "a-c"), Error);
  EXPECT_THROW(Layout::from_strings("a,b", 2, "ab"), Error);
}

TEST(Sequence, FromFramesIsDimsByFramesMatrix) {
  Layout l({"a", "b"}, 2);
  std::vector<Frame> frames(3, Frame(2));
  for (int j = 0; j < 3; ++j) {
    frames[j].time = j * 0.5;
    frames[j].markers[0] = Marker::at(j, 10 + j);
    frames[j].markers[1] = Marker::at(100 + j, 200 + j);
  }
  Sequence s = Sequence::from_frames(l, frames, "M1");
  ASSERT_EQ(s.X.rows(), 4);
  ASSERT_EQ(s.X.cols(), 3);
  EXPECT_EQ(s.X(3, 2), 202.0);
  EXPECT_EQ(s.vectorised()(4), 1.0);  // frame 1, marker a, u
  EXPECT_DOUBLE_EQ(s.t_end, 1.0);
  Frame back = s.frame(l, 2, 1.0);
  EXPECT_EQ(back.markers[1].p[0], 102.0);
  frames[1].markers[1] = Marker{};
  EXPECT_THROW(Sequence::from_frames(l, frames), Error);
}

// make fuzz (lda_state) found it: a layout read from a state file quoted a bone holding a newline
// as it was, so the error was two lines (corpus/lda_state/layout-bone-with-a-newline-...).
TEST(Layout, ErrorsQuoteNamesAndBonesAsOnePrintableLine) {
  for (auto [names, bones] : {std::pair<const char*, const char*>{"a,b", "a-x\nframes 3"},
                              {"a,b", "a\x1b[2Jb"},
                              {"a,b\nc", ""}}) {
    try {
      Layout::from_strings(names, 2, bones);
      ADD_FAILURE() << "accepted " << names << " / " << bones;
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
      EXPECT_EQ(m.find('\x1b'), std::string::npos) << m;
      EXPECT_NE(m.find("\\x"), std::string::npos) << m;
    }
  }
}
