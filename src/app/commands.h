// Commands implemented in their own files.
#pragma once
int cmd_view(int argc, char **argv);
int cmd_diff(int argc, char **argv);
int cmd_sh(int argc, char **argv);
int cmd_bake(int argc, char **argv);
