#pragma once
// The columns of run_samples, listed once: the writer binds them, the repository reads them,
// the CSV export names them, in this order. Column 0 is run_id. A column added here needs its
// migration in schema.cc (tests/db/schema_test.cc checks that the table and the schema agree).
#include <functional>
#include <string>
#include <vector>

#include "db/run_types.h"
#include "db/sqlite.h"

namespace magnav::db {

struct SampleColumn {
  std::string name;
  // Binds the sample's value at parameter `index` (1-based); NaN and unknown flags bind NULL.
  std::function<void(sql::Statement&, int index, const Sample&)> bind;
  // Reads result column `col` (0-based) into the sample; NULL leaves the default (NaN, unknown).
  std::function<void(const sql::Statement&, int col, Sample&)> read;
  // The value as CSV text (empty for NULL).
  std::function<std::string(const Sample&)> text;
};

const std::vector<SampleColumn>& sample_columns();
// Index of the first column added by schema version 5 (alpha_odometry).
inline constexpr std::size_t kFirstSchema5Column = 24;
// "run_id, seq, t_s, ..." (all columns, in order).
std::string sample_column_list();

}  // namespace magnav::db
