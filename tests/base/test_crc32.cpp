#include <gtest/gtest.h>

#include "base/crc32.hpp"

// Reference values: the CRC-32 check value of the catalogue of parametrised CRCs (CRC-32/ISO-HDLC,
// as zlib and PNG compute it) and zlib's crc32() of the strings below.
TEST(Crc32, MatchesTheStandardCheckValues) {
  EXPECT_EQ(mimic::crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(mimic::crc32(""), 0x00000000u);
  EXPECT_EQ(mimic::crc32("a"), 0xE8B7BE43u);
  EXPECT_EQ(mimic::crc32("The quick brown fox jumps over the lazy dog"), 0x414FA339u);
}

TEST(Crc32, FedInPiecesGivesTheSame) {
  const std::string s = "The quick brown fox jumps over the lazy dog";
  for (std::size_t cut = 0; cut <= s.size(); ++cut) {
    mimic::Crc32 c;
    c.update(std::string_view(s).substr(0, cut));
    c.update(std::string_view(s).substr(cut));
    EXPECT_EQ(c.value(), 0x414FA339u) << cut;
  }
}
