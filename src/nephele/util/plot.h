// plot.h: line plots as PNG, drawn by gnuplot (Debian's gnuplot-nox) run as a process.
#pragma once

#include <string>
#include <vector>

namespace nephele {

struct PlotSeries {
    std::string title;
    std::vector<double> x, y;
    bool secondAxis = false;  // plotted against the right-hand y axis
    bool points = false;      // points instead of a line
};

struct PlotOptions {
    std::string title, xLabel, yLabel, y2Label;
    bool logX = false, logY2 = false;
    int width = 800, height = 500;
};

// Writes a PNG of the series, atomically. Throws Error naming path when gnuplot is missing or
// fails (the message says how to install it).
void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace nephele
