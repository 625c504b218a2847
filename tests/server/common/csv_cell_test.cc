#include "server/common/csv_cell.h"

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

TEST(CsvCellTest, FormulaStartsAreNeutralised) {
  EXPECT_EQ(CsvTextCell("=HYPERLINK(\"http://x\")"), "\"'=HYPERLINK(\"\"http://x\"\")\"");
  EXPECT_EQ(CsvTextCell("+1"), "'+1");
  EXPECT_EQ(CsvTextCell("-cmd"), "'-cmd");
  EXPECT_EQ(CsvTextCell("@SUM(A1)"), "'@SUM(A1)");
  EXPECT_EQ(CsvTextCell("\tx"), "'\tx");
}

TEST(CsvCellTest, PlainTextIsKeptAndSeparatorsQuoted) {
  EXPECT_EQ(CsvTextCell("rmpc-kinematic"), "rmpc-kinematic");
  EXPECT_EQ(CsvTextCell(""), "");
  EXPECT_EQ(CsvTextCell("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvTextCell("line\nbreak"), "\"line\nbreak\"");
}

}  // namespace
}  // namespace wmrlab
