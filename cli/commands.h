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
int cmd_view(int argc, char** argv);

// `wvol bench SUB`, one per benchmark engine of the evaluation library.
int cmd_bench_codec(int argc, char** argv);
int cmd_bench_access(int argc, char** argv);
int cmd_bench_render(int argc, char** argv);
int cmd_bench_mpi_model(int argc, char** argv);
int cmd_bench_lod(int argc, char** argv);
int cmd_bench_scene(int argc, char** argv);

}  // namespace wvol::cli
