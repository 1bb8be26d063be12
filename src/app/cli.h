// The command line: `bounce CMD [options]`. cli_main returns the process exit code
// (0 ok, 1 runtime failure, 2 bad input or usage, 3 Vulkan validation messages were reported).
#pragma once
int cli_main(int argc, char **argv);
