#include "nephele/util/plot.h"

#include "nephele/util/error.h"
#include "nephele/util/file_io.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <unistd.h>

namespace nephele {

namespace {

// gnuplot's strings are in single quotes; a quote inside is doubled.
std::string gq(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
    return out + "'";
}

}  // namespace

void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const PlotOptions& o) {
    checkOutputPath(path);
    if (std::system("command -v gnuplot >/dev/null 2>&1") != 0)
        throw fileError(path, "gnuplot is not installed (apt-get install gnuplot-nox): cannot draw the plot");
    namespace fs = std::filesystem;
    writeFileAtomicWith(path, ".png", [&](const std::string& png) {
        const std::string data = png + ".dat", script = png + ".gp";
        {
            std::ofstream d(data);
            for (const PlotSeries& s : series) {
                for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) d << s.x[i] << ' ' << s.y[i] << '\n';
                d << "\n\n";  // a gnuplot data block per series
            }
            std::ofstream g(script);
            g << "set terminal pngcairo size " << o.width << "," << o.height << "\n"
              << "set termoption noenhanced\n"
              << "set output " << gq(png) << "\nset grid\nset key bottom right\n"
              << "set title " << gq(o.title) << "\nset xlabel " << gq(o.xLabel) << "\nset ylabel " << gq(o.yLabel)
              << "\n";
            if (o.logX) g << "set logscale x\n";
            if (!o.y2Label.empty()) g << "set y2label " << gq(o.y2Label) << "\nset y2tics\nset ytics nomirror\n";
            if (o.logY2) g << "set logscale y2\n";
            g << "plot ";
            for (size_t k = 0; k < series.size(); ++k)
                g << (k ? ", " : "") << gq(data) << " index " << k << (series[k].secondAxis ? " axes x1y2" : "")
                  << (series[k].points ? " with points pt 7 ps 1.5" : " with lines lw 2") << " title "
                  << gq(series[k].title);
            g << "\n";
        }
        int status = std::system(fmt::format("gnuplot {} 2>/dev/null", gq(script)).c_str());
        std::remove(data.c_str());
        std::remove(script.c_str());
        if (status != 0) throw fileError(path, "gnuplot failed to draw the plot");
    });
}

}  // namespace nephele
