#include "nephele/io/colour_table.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

namespace nephele {

namespace bundled {
extern const char* const kGeoipsInfraredCsv;  // colour_tables_data.cpp, made from data/colour_tables/
}

namespace {

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return {};
    return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

// "# units: ..." of a table: "C", "K" or "" (none).
std::string parseUnits(const std::string& u, int number, const std::string& name) {
    if (u == "c" || u == "degc" || u == "celsius") return std::string(1, 'C');
    if (u == "k" || u == "kelvin") return std::string(1, 'K');
    if (!u.empty() && u != "none")
        throw fileError(name, fmt::format("line {}: units '{}': expected C, K or none", number, u));
    return {};
}

// The candidates of each cell of a 16^3 cube over 8-bit RGB: the entries that can be nearest to
// some colour in the cell (their least distance to the cell is at most the least, over all
// entries, of the greatest distance), so a lookup compares only a few entries.
struct LookupCube {
    static constexpr int kCells = 16, kCellSize = 256 / kCells;
    std::vector<std::vector<uint16_t>> candidates;

    explicit LookupCube(const ColourTable& t) : candidates(size_t(kCells) * kCells * kCells) {
        tbb::parallel_for(0, kCells, [&](int r) {
            for (int g = 0; g < kCells; ++g)
                for (int b = 0; b < kCells; ++b) {
                    const int lo[3] = {r * kCellSize, g * kCellSize, b * kCellSize};
                    std::vector<double> nearest(t.colours.size());
                    double bound = std::numeric_limits<double>::max();
                    for (size_t e = 0; e < t.colours.size(); ++e) {
                        double dmin = 0, dmax = 0;
                        for (int c = 0; c < 3; ++c) {
                            const double v = t.colours[e][size_t(c)], a = lo[c], z = lo[c] + kCellSize - 1;
                            const double below = v < a ? a - v : v > z ? v - z : 0.0;
                            const double far = std::max(std::abs(v - a), std::abs(v - z));
                            dmin += below * below;
                            dmax += far * far;
                        }
                        nearest[e] = dmin;
                        bound = std::min(bound, dmax);
                    }
                    auto& list = candidates[cell(lo[0], lo[1], lo[2])];
                    for (size_t e = 0; e < t.colours.size(); ++e)
                        if (nearest[e] <= bound) list.push_back(uint16_t(e));
                }
        });
    }
    static size_t cell(int r, int g, int b) {
        return (size_t(r / kCellSize) * kCells + size_t(g / kCellSize)) * kCells + size_t(b / kCellSize);
    }
    // The nearest entry to (r, g, b) and its squared distance.
    std::pair<int, int> nearest(const ColourTable& t, int r, int g, int b) const {
        int best = 0, bestD = std::numeric_limits<int>::max();
        for (uint16_t e : candidates[cell(r, g, b)]) {
            const auto& c = t.colours[e];
            const int dr = r - c[0], dg = g - c[1], db = b - c[2];
            const int d = dr * dr + dg * dg + db * db;
            if (d < bestD) bestD = d, best = e;
        }
        return {best, bestD};
    }
};

}  // namespace

std::vector<std::string> bundledColourTables() { return {"geoips-infrared"}; }

ColourTable parseColourTable(std::istream& in, const std::string& name) {
    ColourTable t;
    t.name = name;
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
        ++number;
        const std::string s = trim(line);
        if (s.empty()) continue;
        if (s[0] == '#') {
            const std::string c = lower(trim(s.substr(1)));
            if (c.rfind("units:", 0) == 0) t.units = parseUnits(trim(c.substr(6)), number, name);
            continue;
        }
        if (lower(s) == "r,g,b,value") continue;
        std::vector<std::string> fields;
        std::stringstream ss(s);
        for (std::string f; std::getline(ss, f, ',');) fields.push_back(trim(f));
        if (fields.size() != 4)
            throw fileError(name,
                            fmt::format("line {}: '{}' has {} fields; expected r,g,b,value", number, s, fields.size()));
        std::array<uint8_t, 3> colour{};
        for (int c = 0; c < 3; ++c) {
            size_t used = 0;
            int v = -1;
            try {
                v = std::stoi(fields[size_t(c)], &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (used != fields[size_t(c)].size() || v < 0 || v > 255)
                throw fileError(name, fmt::format("line {}: colour component '{}' is not an integer 0 to 255", number,
                                                  fields[size_t(c)]));
            colour[size_t(c)] = uint8_t(v);
        }
        double value = std::numeric_limits<double>::quiet_NaN();
        size_t used = 0;
        try {
            value = std::stod(fields[3], &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (used != fields[3].size() || !std::isfinite(value) || std::abs(value) > 1e30)
            throw fileError(name, fmt::format("line {}: value '{}' is not a finite number", number, fields[3]));
        t.colours.push_back(colour);
        t.values.push_back(float(value));
        if (t.colours.size() > 65535)
            throw fileError(name, "has more than 65535 colours; a colour table has at most 65535");
    }
    if (in.bad()) throw fileError(name, "cannot read the colour table");
    if (t.colours.empty()) throw fileError(name, "has no colour: expected lines r,g,b,value");
    return t;
}

ColourTable loadColourTable(const std::string& nameOrFile) {
    const std::string key = lower(nameOrFile);
    if (key == "geoips-infrared" || key == "infrared") {
        std::istringstream in(bundled::kGeoipsInfraredCsv);
        return parseColourTable(in, "geoips-infrared");
    }
    std::error_code ec;
    if (!std::filesystem::exists(nameOrFile, ec))
        throw fileError(nameOrFile, fmt::format("no such colour table: neither a file nor a bundled table ({})",
                                                fmt::join(bundledColourTables(), ", ")));
    if (std::filesystem::is_directory(nameOrFile, ec)) throw fileError(nameOrFile, "is a folder, not a colour table");
    std::ifstream in(nameOrFile);
    if (!in) throw fileError(nameOrFile, "cannot open the colour table");
    return parseColourTable(in, nameOrFile);
}

namespace {

// One entry a colour: a colour listed more than once (a ramp with fewer 8-bit levels than
// entries) stands for all its entries' values, and is inverted to their mean.
ColourTable distinctColours(const ColourTable& t) {
    ColourTable out;
    out.name = t.name;
    out.units = t.units;
    std::vector<std::array<uint8_t, 3>> sorted = t.colours;
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    std::vector<double> sum(sorted.size(), 0.0);
    std::vector<int> count(sorted.size(), 0);
    for (size_t e = 0; e < t.colours.size(); ++e) {
        const size_t k = size_t(std::lower_bound(sorted.begin(), sorted.end(), t.colours[e]) - sorted.begin());
        sum[k] += double(t.values[e]);
        ++count[k];
    }
    // In the table's order of first appearance, so that messages and the cube follow it.
    std::vector<uint8_t> done(sorted.size(), 0);
    for (const auto& c : t.colours) {
        const size_t k = size_t(std::lower_bound(sorted.begin(), sorted.end(), c) - sorted.begin());
        if (done[k]) continue;
        done[k] = 1;
        out.colours.push_back(c);
        out.values.push_back(float(sum[k] / count[k]));
    }
    return out;
}

}  // namespace

ColourInversion invertColourTable(const std::array<Image, 3>& rgb, const ColourTable& given, double tolerance) {
    const Image& red = rgb[0];
    const ColourTable table = distinctColours(given);
    const LookupCube cube(table);
    ColourInversion out;
    out.values = red;
    out.values.conversion = fmt::format("colour table {} inverted (nearest colour)", table.name);
    const size_t n = red.size();
    std::vector<float> distance(n, -1.0f);
    auto byte = [](float v) { return std::clamp(int(std::lround(double(v) * 255.0)), 0, 255); };
    const int rows = red.height, W = red.width;
    tbb::parallel_for(0, rows, [&](int y) {
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * size_t(W) + size_t(x);
            if (!red.valid[i]) continue;
            const auto [e, d2] =
                cube.nearest(table, byte(rgb[0].pixels[i]), byte(rgb[1].pixels[i]), byte(rgb[2].pixels[i]));
            out.values.pixels[i] = table.values[size_t(e)];
            distance[i] = std::sqrt(float(d2));
        }
    });
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
        if (distance[i] < 0) continue;
        ++out.validPixels;
        sum += distance[i];
        out.maxDistance = std::max(out.maxDistance, double(distance[i]));
        if (distance[i] > tolerance) {
            ++out.farPixels;
            out.values.valid[i] = 0;
        }
    }
    out.meanDistance = out.validPixels ? sum / double(out.validPixels) : 0.0;
    return out;
}

std::vector<uint8_t> recolour(const Image& values, const ColourTable& table) {
    // Entries sorted by value: the nearest value by binary search.
    std::vector<size_t> order(table.values.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return table.values[a] < table.values[b]; });
    std::vector<float> sorted(order.size());
    for (size_t i = 0; i < order.size(); ++i) sorted[i] = table.values[order[i]];
    std::vector<uint8_t> out(values.size() * 3, 0);
    for (size_t i = 0; i < values.size(); ++i) {
        if (!values.valid[i]) continue;
        const float v = values.pixels[i];
        size_t k = size_t(std::lower_bound(sorted.begin(), sorted.end(), v) - sorted.begin());
        if (k == sorted.size() || (k > 0 && v - sorted[k - 1] <= sorted[k] - v)) k = k == 0 ? 0 : k - 1;
        const auto& c = table.colours[order[k]];
        for (int ch = 0; ch < 3; ++ch) out[i * 3 + size_t(ch)] = c[size_t(ch)];
    }
    return out;
}

}  // namespace nephele
