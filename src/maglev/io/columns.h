#pragma once
/// Units of the time-series columns (docs/formats.md 2.2-2.4), for the files that carry them
/// (timeseries.h5's `unit` attributes, the .mat export's `maglev_units`).

#include <string>
#include <string_view>

namespace maglev::io {

/// The SI unit of a time-series column by its name ("m", "m/s", "m/s^2", "A", "N", "rad", "s",
/// "A^2 s/m", "-" for dimensionless); "" for a name the table does not know.
std::string columnUnit(std::string_view column);

}  // namespace maglev::io
