#include <gtest/gtest.h>

#include "base/text.hpp"

TEST(Text, Utf8ValidityFollowsTheStandard) {
  EXPECT_TRUE(mimic::valid_utf8(""));
  EXPECT_TRUE(mimic::valid_utf8("plain ascii"));
  EXPECT_TRUE(
      mimic::valid_utf8("gr\xc3\xbc\xc3\x9f"
                        "en \xe6\x8c\xa5\xe6\x89\x8b \xf0\x9f\xa4\x96"));
  std::size_t at = 99;
  EXPECT_FALSE(mimic::valid_utf8("ab\xff", &at));
  EXPECT_EQ(at, 2u);
  EXPECT_FALSE(mimic::valid_utf8("\xc0\xaf"));          // overlong '/'
  EXPECT_FALSE(mimic::valid_utf8("\xed\xa0\x80"));      // a surrogate
  EXPECT_FALSE(mimic::valid_utf8("\xf4\x90\x80\x80"));  // past U+10FFFF
  EXPECT_FALSE(mimic::valid_utf8("\xe6\x8c"));          // cut short
}

TEST(Text, LabelsAreShortUtf8WithoutControlCharacters) {
  EXPECT_EQ(mimic::label_problem("M2+M5"), "");
  EXPECT_EQ(mimic::label_problem("raise right hand"), "");
  EXPECT_EQ(mimic::label_problem("gr\xc3\xbc\xc3\x9f"
                                 "en"),
            "");
  EXPECT_EQ(mimic::label_problem(""), "a label may not be empty");
  EXPECT_EQ(mimic::label_problem(std::string(300, 'a')),
            "a label has at most 256 bytes, this one has 300");
  EXPECT_EQ(mimic::label_problem(std::string(256, 'a')), "");
  std::size_t at = 0;
  EXPECT_EQ(mimic::label_problem("wave\x1b[2J", &at),
            "a label may not hold control characters (U+001B at byte 5)");
  EXPECT_EQ(at, 4u);
  EXPECT_EQ(mimic::label_problem("a\tb"),
            "a label may not hold control characters (U+0009 at byte 2)");
  EXPECT_EQ(mimic::label_problem("x\xc2\x9b"
                                 "1m"),  // C1 CSI
            "a label may not hold control characters (U+009B at byte 2)");
  EXPECT_EQ(mimic::label_problem("ab\xfe", &at), "a label must be UTF-8 text; byte 3 is not");
  EXPECT_EQ(at, 2u);
}
