// commands.h: one function per subcommand, each returning its CLI11 app and what runs it.
#pragma once

#include "nephele/util/error.h"

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace nephele::cli {

// A subcommand: its parser (owned by the root app) and the action run after a good parse.
struct Command {
    CLI::App* app = nullptr;
    std::function<int()> run;
};

Command makeFitCommand(CLI::App& root);
Command makeMaskCommand(CLI::App& root);
Command makeRenderCommand(CLI::App& root);
Command makeAnimateCommand(CLI::App& root);
Command makeBackgroundCommand(CLI::App& root);
Command makeMosaicCommand(CLI::App& root);
Command makeExportCommand(CLI::App& root);
Command makeDemoCommand(CLI::App& root);
Command makeViewCommand(CLI::App& root);

// A usage error found after parsing (exit status 2), e.g. flags that contradict each other.
using nephele::UsageError;

}  // namespace nephele::cli
