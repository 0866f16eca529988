#pragma once
/// \file
/// ANSUR II (2012 US Army Anthropometric Survey) public-release subject tables
/// (../shared/data/ansur2): one row per subject, body dimensions as integers in mm.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

/// One surveyed person: every numeric body dimension by its lower-case column name, in
/// metres (the file's mm converted here), and the `Gender` column ("Male" / "Female").
struct AnsurSubject {
  std::map<std::string, double> dimension_m;
  std::string gender;
};

/// Reads an ANSUR II CSV (comma-separated, one header row, Latin-1 text). Columns that are
/// integers in every row are read as dimensions in mm, except `weightkg` (0.1 kg), `Heightin`,
/// `Weightlbs`, `Age` and `SubjectNumericRace`, which are not lengths and are left out.
/// Errors name the file and line: a row with a different number of fields than the header,
/// a non-numeric value in a dimension column, no `stature` or `Gender` column, an empty file.
Result<std::vector<AnsurSubject>> read_ansur_csv(const std::filesystem::path& file);

}  // namespace anatomirror::io
