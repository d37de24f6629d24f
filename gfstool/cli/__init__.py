"""The command-line interface: one module per subcommand, each parsing, loading, calling one library
function and rendering. Only this package turns GfsError into one line on stderr and an exit code."""
