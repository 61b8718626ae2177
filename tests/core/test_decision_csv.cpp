// Decisions CSV: the rows decisionenc writes read back; quoting of odd labels.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "base/error.hpp"
#include "core/decision_csv.hpp"
#include "tests/base/comma_locale.hpp"

using namespace mimic;

TEST(DecisionCsv, HeaderAndRowsWithAndWithoutTrueLabel) {
  EXPECT_EQ(decision_csv_header(false), "start,end,label,distance,margin,unknown\n");
  EXPECT_EQ(decision_csv_header(true), "start,end,label,distance,margin,unknown,true_label\n");
  DecisionRow r{4.0333333333, 7.1, "M2", 0.41234567, 0.33, false, "M2"};
  EXPECT_EQ(decision_csv_row(r, true), "4.033333,7.1,M2,0.412346,0.33,false,M2\n");
  EXPECT_EQ(decision_csv_row(r, false), "4.033333,7.1,M2,0.412346,0.33,false\n");
  r.unknown = true;
  r.distance = std::numeric_limits<double>::infinity();
  r.label = "";
  EXPECT_EQ(decision_csv_row(r, false), "4.033333,7.1,,inf,0.33,true\n");
}

TEST(DecisionCsv, ReadsBackWhatItWrites) {
  std::string text = decision_csv_header(true);
  const DecisionRow a{0, 1.5, "raise, then wave", 2, 1, false, "say \"hi\""};
  const DecisionRow b{2, 3, "M1", 0.5, 0.25, true, ""};
  text += decision_csv_row(a, true) + decision_csv_row(b, true);
  bool truth = false;
  const auto rows = parse_decision_csv(text, "d.csv", &truth);
  EXPECT_TRUE(truth);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].label, a.label);
  EXPECT_EQ(rows[0].true_label, a.true_label);
  EXPECT_EQ(rows[0].end, 1.5);
  EXPECT_TRUE(rows[1].unknown);
  EXPECT_EQ(rows[1].true_label, "");
}

// decisionenc writes these inside gst-launch-1.0, which takes the user's locale: under a German
// one the rows are still the C locale's (a decimal comma would add fields), and read back.
TEST(DecisionCsv, TheSameRowsUnderAGermanLocale) {
  const DecisionRow r{4.0333333333, 7.1, "M2", 0.41234567, 0.33, false, "M2"};
  const mimic::test::ScopedCommaLocale de;
  if (!de.ok) GTEST_SKIP() << de.why;
  const std::string text = decision_csv_header(true) + decision_csv_row(r, true);
  EXPECT_EQ(text,
            "start,end,label,distance,margin,unknown,true_label\n"
            "4.033333,7.1,M2,0.412346,0.33,false,M2\n");
  const auto rows = parse_decision_csv(text, "d.csv", nullptr);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].end, 7.1);
  EXPECT_EQ(rows[0].distance, 0.412346);
}

TEST(DecisionCsv, RefusesOtherFiles) {
  EXPECT_THROW(parse_decision_csv("start,end,label\n0,1,a\n", "r.csv"), ParseError);
  EXPECT_THROW(parse_decision_csv("", "e.csv"), ParseError);
  EXPECT_THROW(parse_decision_csv(decision_csv_header(false) + "0,1,a,x,0,false\n", "d.csv"),
               ParseError);
}
