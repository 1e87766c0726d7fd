"""Files and plugins: the format registry, plugin loading, the hook specifications,
atomic output, install hints and progress bars. Above the model, below the API."""
