// colour_table.h: colour-enhanced images back to the values they show. Agencies and GeoIPS
// publish infrared disks through a colour table (grey for warm, blue/green/red for cold tops);
// inverting it gives back the brightness temperature, so cold tops are the brightest cloud.
#pragma once

#include "nephele/core/image.h"

#include <array>
#include <cstdint>
#include <istream>
#include <string>
#include <vector>

namespace nephele {

// A table of 8-bit sRGB colours and the value each stands for. units "C" or "K": the values
// are brightness temperatures (the infrared rule applies); "" : any other quantity, where a
// larger value is a brighter intensity.
struct ColourTable {
    std::string name;  // the bundled name or the file's path, for messages and the model
    std::string units;
    std::vector<std::array<uint8_t, 3>> colours;
    std::vector<float> values;
};

// The bundled tables by name: "geoips-infrared" (also "Infrared", GeoIPS's own name).
std::vector<std::string> bundledColourTables();
// A bundled table by name, else a CSV file: lines "r,g,b,value" (0-255 each, any finite value),
// an optional header line "r,g,b,value", "#" comments, "# units: C|K" to say the values are
// brightness temperatures. Throws Error naming the file and the line.
ColourTable loadColourTable(const std::string& nameOrFile);
// The stream twin of the CSV reader; name is used in messages.
ColourTable parseColourTable(std::istream& in, const std::string& name);

// The values of an RGB image (8-bit channels as v / 255, loadImageChannels): each valid
// pixel's nearest table colour (Euclidean in 8-bit RGB, through a 16^3 lookup cube of the
// candidates for each cell), its value; a colour listed more than once, the mean of its
// entries' values. Pixels farther than toleranceRgb from every colour are masked and counted.
struct ColourInversion {
    Image values;                              // the table's values; valid = the image's valid and near a colour
    size_t farPixels = 0;                      // valid pixels farther than toleranceRgb from every colour
    size_t validPixels = 0;                    // valid pixels of the image
    double meanDistance = 0, maxDistance = 0;  // over the valid pixels, 8-bit RGB units
};
ColourInversion invertColourTable(const std::array<Image, 3>& rgb, const ColourTable& table, double toleranceRgb);

// The colour of the entry whose value is nearest to each value (the table's forward use):
// 8-bit RGB, three bytes a pixel, row-major; masked pixels black.
std::vector<uint8_t> recolour(const Image& values, const ColourTable& table);

}  // namespace nephele
