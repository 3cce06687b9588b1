// animate.h: clouds between satellite images taken hours apart (Sect. 4): metaballs of image A
// moved along the flow, matched to those of image B (case 1), faded out (case 2) or in (case 3).
#pragma once

#include "nephele/animate/flow.h"
#include "nephele/core/geo.h"
#include "nephele/core/model.h"
#include "nephele/render/render.h"
#include "nephele/render/viewer_export.h"
#include "nephele/util/file_io.h"

#include <functional>

#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nephele {

// Sect. 4.1: bOfA[i] = the metaball of B that A's metaball i moves into, or -1 (case 2);
// aOfB[j] = -1 for B's metaballs no A metaball moves into (case 3).
struct Match {
    std::vector<int> bOfA, aOfB;
    int moved = 0, faded = 0, appeared = 0;  // cases 1, 2, 3
    int byId = 0;                            // of the moved: matched by identity (coherent fits)
};

// Identities first (coherent fits): A's metaball i (a[i], in advectedA's order) with an id moves
// into B's metaball of the same id, wherever it is. Then Sect. 4.1 for the rest: each advected A
// metaball not yet matched, in A's order, with the closest not yet associated B metaball within
// maxDistance pixels (in the image plane). With wrapWidth > 0 (a whole-Earth map of that width)
// x distances are measured the short way round, across the date line. a empty: distance only.
Match matchMetaballs(const std::vector<Vec2>& advectedA, const std::vector<Metaball>& b, float maxDistance,
                     int wrapWidth = 0, std::span<const Metaball> a = {});

// One interval A -> B with its flow and match.
struct Interval {
    const CloudModel* a = nullptr;
    const CloudModel* b = nullptr;
    Flow flow;
    std::vector<Vec2> advectedA;  // A's centres moved over the whole interval
    Match match;
};

// Advects A through flow and matches it to B. On a map that wraps (a's projection) positions
// are kept in [0, width) and matched across the date line.
Interval planInterval(const CloudModel& a, const CloudModel& b, Flow flow, float matchDistance);

// The model at fraction s in [0, 1] of the interval: case 1 interpolates centre (along the
// flow: advect(A, s) + s (B - advect(A, 1))), height, radius and density linearly; case 2 is
// advected with density (1 - s) q; case 3 is B advected backwards by (1 - s) with density s q.
// The model's vertical scale and base height go linearly from A's to B's; its other fields are
// A's (a sequence shares size, pixel size and projection; renderAnimation checks them).
// At s = 0 it is A exactly (A's metaballs, in A's order); at s = 1 it holds B's metaballs.
// On a map that wraps a metaball crossing the date line goes the short way round.
CloudModel interpolateModel(const Interval& interval, float s);

// Grey images a and b (the interval's source images, of its models' size) interpolated along
// the interval's flow at fraction s: (1 - s) a(x moved back by s) + s b(x moved on by 1 - s),
// bilinear between pixel centres; valid where both are valid at x. For the flicker measure.
Image interpolateImages(const Interval& interval, const Image& a, const Image& b, float s);

// Hours between two files from the time stamps in their names (YYYYMMDD_HHMMZ, as in
// irma_goes13_ir_20170907_1215Z.png); empty when either has none.
std::optional<double> hoursBetweenNames(const std::string& a, const std::string& b);

// Writes an H.264 MP4 (yuv420p) of frames DIR/frame_%04d.png with ffmpeg, atomically.
// Throws Error when ffmpeg is missing or fails.
void writeVideo(const std::string& frameDir, int firstFrame, double fps, const std::string& output);

// Where an animation is, reported after each frame of its range (rendered, or found complete in
// the output folder and kept): frame - firstFrame + 1 of the range's total frames are done.
struct AnimationProgress {
    int frame = 0;       // the frame just done
    int done = 0;        // frames of the range done, this one included
    int total = 0;       // frames in the range
    double seconds = 0;  // the time this frame took to render (0 when kept)
};

// A whole animation: flow and matching per interval, one camera/extinction/lattice spacing for
// all frames, frames DIR/frame_NNNN.png, an optional video, and DIR/animation.json.
struct AnimationOptions {
    std::string outDir;
    std::string flow = "auto";   // FILE.json, FILE.svg (curves for every interval) or auto
    float influence = 50;        // D of Eq. 9, pixels
    float matchDistance = 6;     // pixels
    int framesPerInterval = 4;   // of an interval of the median length (FrameSchedule)
    double intervalHours = 1.0;  // when the names carry no time stamp
    // --times: one YYYYMMDD_HHMMZ time stamp per input, in place of those in the names.
    std::vector<std::string> times;
    int firstFrame = 0, lastFrame = -1;  // -1: the last frame
    RenderOptions render;
    bool force = false;  // re-render frames that already exist in outDir (else kept: resume)
    std::string video;   // MP4 to write, or empty
    double fps = 24;
    std::function<void(const AnimationProgress&)> progress;  // called after each frame
    // The globe view's sub-solar point moving linearly from first to second over the frames
    // (a day-to-night sequence); with it one model is enough.
    std::optional<std::pair<LatLon, LatLon>> sunPath;
    // The images the models were fitted to (intensities, valid mask; one per model, of their
    // size), for the flicker measure in animation.json; empty (or any of another size): none.
    std::vector<Image> sources;
    // Beside each frame's PNG: its interpolated model (frame_NNNN.json, with its background
    // image frame_NNNN.background.png when the backgrounds are images) and/or its density as an
    // OpenVDB volume (frame_NNNN.vdb, exportVdb with the sequence's extinction), for other tools.
    bool models = false, vdb = false;
    std::string fits;       // how the models were made ("coherent", "independent"), for animation.json
    double fitSeconds = 0;  // the time the fits took, for animation.json's stage_seconds
};

struct IntervalReport {
    std::string from, to;
    double hours = 0;
    bool gap = false;  // over 1.5 times the sequence's median interval: a frame is missing
    int frames = 0;    // its frames (FrameSchedule): in proportion to its hours
    Match match;
};

struct AnimationReport {
    std::vector<IntervalReport> intervals;
    int firstFrame = 0, lastFrame = 0, totalFrames = 0;
    int keptFrames = 0;  // frames found complete in outDir and not re-rendered
    double secondsPerFrame = 0;
    // Mean absolute change of the 8-bit frames between consecutive frames: median and largest;
    // and the median over consecutive frames of the median over pixels of |change| (mean of R, G, B).
    double medianChange = 0, maxChange = 0, medianPixelChange = 0;
    // The flicker measure (options.sources given): over consecutive frames, the median of the
    // median over the cloud pixels of |change| of the frame models' Eq. 6 and of the source
    // images interpolated along the flow, both in intensity in the source's image plane; and
    // the largest of the model's. 0: not measured.
    double flickerModel = 0, flickerSource = 0, flickerModelMax = 0;
    // Seconds spent in each stage of renderAnimation (the fits are the caller's).
    std::vector<std::pair<std::string, double>> stageSeconds;
};

// The checks of the options' ranges (--flow-influence, --match-distance, --frames-per-interval
// 1..10000, --interval-hours, --fps, --times stamps that increase), for the CLI and the Python module alike: throws
// UsageError naming the flag. renderAnimation and AnimationFrames run them too.
void checkAnimationOptions(const AnimationOptions& options);

// The path of frame f in outDir: outDir/frame_NNNN.png (extension: .json, .vdb for --models, --vdb).
std::string framePath(const std::string& outDir, int frame, const std::string& extension = ".png");

// The frames of an animation folder as nephele animate --models writes it, for the viewer:
// DIR/animation.json's frames first to last and each one's model DIR/frame_NNNN.json, read.
// Throws Error naming the file: DIR/animation.json missing, unreadable or not nephele's (not an
// animation report), a frame's model missing (written without --models, or deleted) or not a
// nephele model.
struct AnimationFolder {
    std::string dir;
    int firstFrame = 0, lastFrame = 0;
    std::vector<std::string> frameModels;  // the file of frame firstFrame + i
    std::vector<CloudModel> models;        // its model
};
AnimationFolder readAnimationFolder(const std::string& dir);

// The browser viewer of an animation folder (nephele view ANIMATION_DIR, nephele demo):
// exportViewer of its frames' models, named by their files, one lattice a frame within
// options.volume.maxNodes (kViewerFrameMaxNodes is the commands' default).
ViewerExportStats exportAnimationViewer(const AnimationFolder& folder, const RgbImage& ground,
                                        const std::string& outDir, ViewerExportOptions options);

// The files renderAnimation writes for the sequence of inputs `names` (frames firstFrame to
// lastFrame, animation.json, the video), named for refuseOverwrite.
std::vector<FileRole> animationOutputFiles(const AnimationOptions& options, const std::vector<std::string>& names);

// names[i] labels models[i] (and gives its time stamp); modelPaths[i] locates its background.
// Throws Error for bad flow files, models of different sizes, pixel sizes or projections, and
// failed writes, and UsageError (refuseOverwrite, before any work) when a file it would write
// is one it reads: names and modelPaths that are files, their background images, the flow file.
AnimationReport renderAnimation(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                const std::vector<std::string>& modelPaths, const RgbImage& ground,
                                const AnimationOptions& options);
// The same for models in memory (the Python module's nephele.animate with out_dir):
// backgrounds[i] is models[i]'s Ib, and reads names the files the models came from (their
// images, masks, model files), refused as outputs as the flow file is.
AnimationReport renderAnimation(const std::vector<CloudModel>& models, const std::vector<std::string>& names,
                                const std::vector<Image>& backgrounds, const std::vector<FileRole>& reads,
                                const RgbImage& ground, const AnimationOptions& options);

// The hours of each interval between consecutive inputs: from options.times, else the time
// stamps in the names (hoursBetweenNames), else options.intervalHours.
std::vector<double> intervalHours(const std::vector<std::string>& names, const AnimationOptions& options);

// The interval and fraction of a frame.
struct FrameTime {
    int interval;
    float s;
};

// Which frames belong to which interval. An interval of the sequence's (lower) median length
// gets framesPerInterval frames and any other its share in proportion to its hours, at least
// one, so that time plays at one speed: a two-hour gap (a missing frame) in an hourly sequence
// gets twice the frames. The last input has a frame of its own. One model (a moving sun only):
// framesPerInterval frames of it.
struct FrameSchedule {
    std::vector<int> frames;  // per interval; empty: one model
    int framesPerInterval = 1;

    int total() const;
    FrameTime at(int frame) const;  // frames past the last are the last input's
};
FrameSchedule frameSchedule(const std::vector<double>& intervalHours, int framesPerInterval);
// For names[i] labelling the inputs (one model: one name).
FrameSchedule frameSchedule(const std::vector<std::string>& names, const AnimationOptions& options);

// An animation's frames one at a time, in memory (the Python module's nephele.animate): the
// checks, flow, matching, one camera, extinction and lattice of renderAnimation, and the same
// frames, without files. names[i] labels models[i] in messages and gives its time stamp;
// backgrounds[i] is its Ib (for the optical flow, options.flow "auto"). options.progress is
// called after each render; options.outDir, force and video are not used. Throws Error as
// renderAnimation does.
class AnimationFrames {
public:
    AnimationFrames(std::vector<CloudModel> models, std::vector<std::string> names, std::vector<Image> backgrounds,
                    RgbImage ground, const AnimationOptions& options);
    int firstFrame() const { return first_; }
    int lastFrame() const { return last_; }
    // The interval reports and frame range (no timings or frame changes).
    const AnimationReport& report() const { return report_; }
    // Frame `frame` (firstFrame..lastFrame), linear radiance; then options.progress.
    RenderResult render(int frame) const;

private:
    std::vector<CloudModel> models_;  // intervals_ point into it: never resized
    RgbImage ground_;
    AnimationOptions options_;
    std::vector<Interval> intervals_;
    RenderOptions render_;
    FrameSchedule schedule_;
    AnimationReport report_;
    int first_ = 0, last_ = 0;
};

}  // namespace nephele
