// nephele: volumetric metaball clouds from satellite images. Dispatches to one subcommand.
#include "commands.h"
#include "huge_pages.h"

#include "nephele/util/error.h"
#include "nephele/util/interrupt.h"

#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

int main(int argc, char** argv) {
    using namespace nephele::cli;
    restartWithHugePageMalloc(argv);  // first: it may run this program again
    auto logger = spdlog::stderr_color_mt("nephele");
    logger->set_pattern("%^%l%$: %v");
    spdlog::set_default_logger(logger);

    CLI::App app{"nephele " NEPHELE_VERSION
                 ": 3D metaball clouds from satellite images "
                 "(Dobashi, Nishita, Yamashita and Okita 1999, and beyond)\n"
                 "Run 'nephele help COMMAND' or 'nephele COMMAND --help' for a command's flags.",
                 "nephele"};
    app.set_version_flag("--version", NEPHELE_VERSION);
    app.require_subcommand(1);
    std::vector<Command> commands{makeFitCommand(app),    makeRenderCommand(app),     makeAnimateCommand(app),
                                  makeExportCommand(app), makeBackgroundCommand(app), makeMosaicCommand(app),
                                  makeMaskCommand(app),   makeDemoCommand(app),       makeViewCommand(app)};
    std::string helpTopic;
    CLI::App* help = app.add_subcommand("help", "Print the usage of one command");
    help->add_option("COMMAND", helpTopic, "The command to describe");

    std::string name = "nephele";
    nephele::installInterruptHandler();
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        for (const Command& c : commands)
            if (c.app->parsed()) name = "nephele " + c.app->get_name();
        std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
        std::fprintf(stderr, "Run '%s --help' for usage.\n", name.c_str());
        return 2;
    }

    if (help->parsed()) {
        for (const Command& c : commands)
            if (c.app->get_name() == helpTopic) {
                std::fputs(c.app->help().c_str(), stdout);
                return 0;
            }
        if (!helpTopic.empty()) {
            std::fprintf(stderr, "nephele: unknown command '%s'\n", helpTopic.c_str());
            std::fputs(app.help().c_str(), stderr);
            return 2;
        }
        std::fputs(app.help().c_str(), stdout);
        return 0;
    }
    for (const Command& c : commands) {
        if (!c.app->parsed()) continue;
        name = "nephele " + c.app->get_name();
        try {
            return c.run();
        } catch (const nephele::Interrupted&) {
            std::fprintf(stderr, "%s: interrupted; outputs already written are complete, none is partial\n",
                         name.c_str());
            return 130;
        } catch (const UsageError& e) {
            std::fprintf(stderr, "%s: %s\nRun '%s --help' for usage.\n", name.c_str(), e.what(), name.c_str());
            return 2;
        } catch (const nephele::Error& e) {
            std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
            return 1;
        } catch (const std::bad_alloc&) {
            std::fprintf(stderr, "%s: error: out of memory\n", name.c_str());
            return 1;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
            return 1;
        }
    }
    return 2;
}
