// Entry points of the tool's subcommands; argv[0] is the command's display name.
#pragma once

namespace wvol::cli {

int cmd_encode(int argc, char** argv);
int cmd_decode(int argc, char** argv);
int cmd_info(int argc, char** argv);
int cmd_check(int argc, char** argv);
int cmd_phantom(int argc, char** argv);
int cmd_bench(int argc, char** argv);
int cmd_render(int argc, char** argv);
int cmd_report(int argc, char** argv);

}  // namespace wvol::cli
