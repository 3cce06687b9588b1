#include "nephele/io/georef.h"

#include "nephele/core/geo.h"
#include "nephele/io/gdal_session.h"
#include "nephele/util/error.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <vector>

#include <fmt/format.h>

namespace nephele {

namespace {

constexpr double kPi = std::numbers::pi;

// One NetCDF variable beside gdalName's, as GDAL's classic raster API reads it; empty when the
// file has none of that size.
std::vector<double> readNetcdfVariable(const std::string& gdalName, const char* var, int width, int height) {
    if (gdalName.rfind("NETCDF:", 0) != 0) return {};
    std::string name = fmt::format("NETCDF:\"{}\":{}", fileOfImageName(gdalName), var);
    gdal::ErrorCapture quiet;
    gdal::DatasetPtr ds(gdal::api().open(name.c_str()));
    if (!ds) return {};
    const gdal::DatasetSize size = gdal::sizeOf(ds.get());
    if (size.width != width || size.height != height || size.bands < 1) return {};
    std::vector<double> v(size_t(width) * size_t(height));
    if (gdal::api().read(ds.get(), 1, 0, NG_F64, v.data(), width, height, 0) != 0) return {};
    return v;
}

// The median finite latitude of each row of a NetCDF latitude variable (GDAL's row order);
// empty when there is none or a row has no finite latitude.
std::vector<double> netcdfRowLatitudes(const std::string& gdalName, int width, int height) {
    std::vector<double> lat;
    for (const char* var : {"latitude", "lat"})
        if (lat = readNetcdfVariable(gdalName, var, width, height); !lat.empty()) break;
    return rowLatitudesFromGrid(lat, width, height);
}

}  // namespace

std::vector<double> rowLatitudesFromGrid(std::span<const double> lat, int width, int height) {
    if (width <= 0 || height <= 0 || lat.size() != size_t(width) * size_t(height)) return {};
    std::vector<double> rows(size_t(height), 0.0), row;
    for (int y = 0; y < height; ++y) {
        row.clear();
        for (int x = 0; x < width; ++x) {
            double v = lat[size_t(y) * size_t(width) + size_t(x)];
            if (std::isfinite(v) && std::abs(v) <= 90) row.push_back(v);
        }
        if (row.empty()) return {};
        std::nth_element(row.begin(), row.begin() + ptrdiff_t(row.size() / 2), row.end());
        rows[size_t(y)] = row[row.size() / 2];
    }
    return rows;
}

GeoInfo geoFromDegreeSpacing(double sxDeg, double syDeg, double centreLatDeg, const std::string& what) {
    GeoInfo geo;
    double kmPerDeg = kPi / 180.0 * kEarthRadiusKm;
    double dx = sxDeg * kmPerDeg * std::cos(centreLatDeg * kPi / 180.0), dy = syDeg * kmPerDeg;
    geo.pixelSizeKm = 0.5 * (dx + dy);
    geo.source =
        fmt::format("{}: {:.6g} deg/px at latitude {:.2f} ({:.3f} x {:.3f} km)", what, sxDeg, centreLatDeg, dx, dy);
    return geo;
}

GeoInfo geoFromLinearSpacing(double sx, double sy, double metresPerUnit, const std::string& what) {
    GeoInfo geo;
    double dx = sx * metresPerUnit / 1000.0, dy = sy * metresPerUnit / 1000.0;
    geo.pixelSizeKm = 0.5 * (dx + dy);
    geo.source = fmt::format("{}: {:.3f} x {:.3f} km", what, dx, dy);
    return geo;
}

GeoInfo geoFromLatLonGrids(std::span<const double> lat, std::span<const double> lon, int width, int height,
                           const std::string& what) {
    GeoInfo geo;
    if (width <= 0 || height <= 0 || lat.size() != size_t(width) * size_t(height) || lon.size() != lat.size())
        return geo;
    // Median spacing between neighbouring pixels with finite coordinates.
    std::vector<double> dx, dy;
    auto ok = [&](size_t i) { return std::isfinite(lat[i]) && std::isfinite(lon[i]) && std::abs(lat[i]) <= 90; };
    for (int y = 0; y + 1 < height; y += std::max(1, height / 64))
        for (int x = 0; x + 1 < width; x += std::max(1, width / 64)) {
            size_t i = size_t(y) * width + x, r = i + 1, d = i + width;
            if (ok(i) && ok(r)) dx.push_back(greatCircleKm({lat[i], lon[i]}, {lat[r], lon[r]}));
            if (ok(i) && ok(d)) dy.push_back(greatCircleKm({lat[i], lon[i]}, {lat[d], lon[d]}));
        }
    if (dx.empty() || dy.empty()) return geo;
    auto median = [](std::vector<double>& v) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        return v[v.size() / 2];
    };
    double mx = median(dx), my = median(dy);
    geo.pixelSizeKm = 0.5 * (mx + my);
    geo.source = fmt::format("{}: median spacing {:.3f} x {:.3f} km", what, mx, my);
    return geo;
}

bool netcdfRowsSouthUp(const std::string& gdalName, int width, int height) {
    std::vector<double> rows = netcdfRowLatitudes(gdalName, width, height);
    return rows.size() > 1 && rows.front() < rows.back();
}

std::vector<double> imageRowLatitudes(const std::string& gdalName) {
    gdal::ErrorCapture quiet;
    gdal::DatasetPtr ds(gdal::api().open(gdalName.c_str()));
    if (!ds) return {};
    const gdal::DatasetSize size = gdal::sizeOf(ds.get());
    const int width = size.width, height = size.height;
    NepheleGdalGeo geo{};
    gdal::api().geo(ds.get(), &geo);
    const double* gt = geo.transform;
    if (geo.hasTransform && geo.hasSrs && geo.geographic && !(gt[1] == 1 && gt[5] == 1)) {
        std::vector<double> rows(size_t(height), 0.0);
        for (int y = 0; y < height; ++y)
            rows[size_t(y)] = std::clamp(gt[3] + gt[5] * (y + 0.5) + gt[4] * width / 2.0, -90.0, 90.0);
        return rows;
    }
    std::vector<double> rows = netcdfRowLatitudes(gdalName, width, height);
    if (rows.size() > 1 && rows.front() < rows.back()) std::reverse(rows.begin(), rows.end());  // as read
    return rows;
}

GeoInfo geoFromTransform(const NepheleGdalGeo& ref, int width, int height) {
    GeoInfo geo;
    if (!ref.hasTransform) return geo;
    const double* gt = ref.transform;
    if (gt[0] == 0 && gt[1] == 1 && gt[2] == 0 && gt[3] == 0 && gt[4] == 0 && gt[5] == 1) return geo;
    if (!ref.hasSrs) return geo;
    double sx = std::hypot(gt[1], gt[4]), sy = std::hypot(gt[2], gt[5]);
    std::string crs = ref.authority && ref.code ? fmt::format("{}:{}", ref.authority, ref.code)
                                                : std::string(ref.name ? ref.name : "CRS");
    if (ref.geographic) {
        // Degrees to km on the sphere, at the image centre's latitude.
        double lat = gt[3] + gt[5] * height / 2.0 + gt[4] * width / 2.0;
        return geoFromDegreeSpacing(sx, sy, lat, crs + " geotransform");
    }
    if (ref.projected) return geoFromLinearSpacing(sx, sy, ref.linearUnits, crs + " geotransform");
    return geo;
}

GeoInfo geoFromLatLonVariables(const std::string& gdalName, int width, int height) {
    if (gdalName.rfind("NETCDF:", 0) != 0) return {};
    std::string file = fileOfImageName(gdalName);
    auto readVar = [&](const char* var) -> std::vector<double> {
        std::string name = fmt::format("NETCDF:\"{}\":{}", file, var);
        gdal::DatasetPtr ds(gdal::api().open(name.c_str()));
        if (!ds) return {};
        const gdal::DatasetSize size = gdal::sizeOf(ds.get());
        if (size.width != width || size.height != height || size.bands < 1) return {};
        std::vector<double> v(size_t(width) * height);
        if (gdal::api().read(ds.get(), 1, 0, NG_F64, v.data(), width, height, 0) != 0) return {};
        return v;
    };
    gdal::ErrorCapture quiet;
    for (auto [latName, lonName] : {std::pair{"latitude", "longitude"}, std::pair{"lat", "lon"}}) {
        std::vector<double> lat = readVar(latName), lon = readVar(lonName);
        if (lat.empty() || lon.empty()) continue;
        // In the image's row order as nephele reads it (north first; netcdfRowsSouthUp), so
        // that the spacing is sampled on the same rows as for any other source of the grids.
        if (netcdfRowsSouthUp(gdalName, width, height))
            for (std::vector<double>* v : {&lat, &lon})
                for (int y = 0; y < height / 2; ++y)
                    std::swap_ranges(v->begin() + ptrdiff_t(y) * width, v->begin() + ptrdiff_t(y + 1) * width,
                                     v->begin() + ptrdiff_t(height - 1 - y) * width);
        GeoInfo geo =
            geoFromLatLonGrids(lat, lon, width, height, fmt::format("NetCDF variables {}/{}", latName, lonName));
        if (geo.pixelSizeKm) return geo;
    }
    return {};
}

std::optional<GeostationaryView> geostationaryFromFile(const std::string& gdalName) {
    gdal::ErrorCapture quiet;
    gdal::DatasetPtr ds(gdal::api().open(gdalName.c_str()));
    if (!ds) return std::nullopt;
    NepheleGdalGeo geo;
    gdal::api().geo(ds.get(), &geo);
    const double* gt = geo.transform;
    if (!geo.hasSrs || !geo.hasTransform || gt[1] == 0 || gt[5] == 0 || !geo.proj4) return std::nullopt;
    const std::string proj4 = geo.proj4;
    if (proj4.find("+proj=geos") == std::string::npos) return std::nullopt;
    auto param = [&](const char* key, double fallback) {
        const size_t at = proj4.find(key);
        return at == std::string::npos ? fallback : std::atof(proj4.c_str() + at + std::strlen(key));
    };
    const double hMetres = param("+h=", 35786023.0);  // the height GDAL scaled x and y by
    const double metres = geo.linearUnits;            // of the geotransform
    GeostationaryView v;
    v.subLonDeg = param("+lon_0=", 0.0);
    v.satHeightKm = hMetres / 1000.0;
    v.sweepX = proj4.find("+sweep=x") != std::string::npos;

    const std::string file = fileOfImageName(gdalName);

    // A CF grid mapping (NetCDF): what the file states, apart from what GDAL took by default.
    std::string ellipsoid;
    const char* gridMapping = gdal::api().metadataItem(ds.get(), 1, "grid_mapping");
    if (gridMapping && *gridMapping) {
        const std::string gm = gridMapping;
        auto attr = [&](const std::string& var, const char* key) -> const char* {
            return gdal::api().metadataItem(ds.get(), 0, (var + "#" + key).c_str());
        };
        if (!attr(gm, "longitude_of_projection_origin"))
            v.noSubLon =
                fmt::format("its grid mapping {} has no longitude_of_projection_origin (GDAL would take 0)", gm);
        if (!attr(gm, "perspective_point_height"))
            v.noHeight = fmt::format(
                "its grid mapping {} has no perspective_point_height (GDAL would take Meteosat's 35,785,831 m "
                "and scale the scan angles by it)",
                gm);
        if (!attr(gm, "sweep_angle_axis") && !attr(gm, "fixed_angle_axis"))
            v.noSweep = fmt::format(
                "its grid mapping {} has neither sweep_angle_axis nor fixed_angle_axis (GDAL would take sweep y; "
                "GOES-R's ABI is x)",
                gm);
        // The scan angles' variables (x and y, as GOES-R names them and GDAL reports them):
        // without units GDAL takes their values for metres.
        for (const char* axis : {"x", "y"}) {
            bool present = false;
            for (int i = 0; const char* entry = gdal::api().metadataEntry(ds.get(), 0, nullptr, i); ++i)
                if (std::strncmp(entry, axis, 1) == 0 && entry[1] == '#') present = true;
            if (present && !attr(axis, "units"))
                throw fileError(file,
                                fmt::format("the fixed grid's variable {} has no units (GOES-R: \"rad\", the scan "
                                            "angle in radians): its values cannot be told from metres",
                                            axis));
        }
        const char* a = attr(gm, "semi_major_axis");
        const char* b = attr(gm, "semi_minor_axis");
        if (a && b) ellipsoid = fmt::format(", ellipsoid {} x {} m read as WGS84", a, b);
    }

    // The fixed grid: square pixels in scan angle, rows south and columns east.
    const double stepX = gt[1] * metres / hMetres, stepY = -gt[5] * metres / hMetres;
    if (gt[2] != 0 || gt[4] != 0)
        throw fileError(file, "its +proj=geos geotransform is rotated: not a satellite's fixed grid");
    if (stepX < 0 || stepY < 0)
        throw fileError(file, fmt::format("its +proj=geos geotransform runs {}: nephele reads fixed grids with the "
                                          "columns east and the rows south (north first)",
                                          stepX < 0 ? "west" : "north"));
    if (std::abs(stepX - stepY) > 1e-3 * std::max(stepX, stepY))
        throw fileError(file, fmt::format("the scan angle of a pixel is {:.6g} rad in x but {:.6g} rad in y: a fixed "
                                          "grid's pixels are square in scan angle (are the x/y variables' scale_factor "
                                          "and units right?)",
                                          stepX, stepY));
    // Scan angle = coordinate / h; the disk's centre is the pixel of angle 0.
    v.scanAnglePerPixel = stepX;
    v.diskCx = -gt[0] / gt[1];
    v.diskCy = -gt[3] / gt[5];
    v.diskRadiusPx = geoLimbScanAngle(v.satHeightKm) / v.scanAnglePerPixel;
    if (!(v.diskRadiusPx >= 1 && v.diskRadiusPx <= 1e5))
        throw fileError(file, fmt::format("its scan angle of {:.6g} rad a pixel puts the Earth's limb {:.4g} pixels "
                                          "from the centre: not a fixed grid (are the x/y variables' scale_factor "
                                          "and units \"rad\" right?)",
                                          v.scanAnglePerPixel, v.diskRadiusPx));
    v.source = fmt::format("+proj=geos in the file (lon_0 {}, h {} km, sweep {}, {:.6g} rad a pixel{})", v.subLonDeg,
                           v.satHeightKm, v.sweepX ? 'x' : 'y', v.scanAnglePerPixel, ellipsoid);
    return v;
}

}  // namespace nephele
