#include "processing_cli.h"

#include <cmath>

namespace ls::cli {

CLI::Option* addPolarOption(CLI::App& app, PolarSize& size, const std::string& flags,
                            const std::string& help) {
  return app
      .add_option_function<std::string>(
          flags,
          [&size, flags](const std::string& text) {
            Result<PolarSize> s = parsePolarSize(text);
            if (!s) throw CLI::ValidationError(flags, s.error());
            size = s.value();
          },
          help)
      ->default_str(polarSizeName(size));
}

void addProcessingOptions(CLI::App& app, ProcessingOptions& o, const ProcessingFlags& which) {
  if (which.lights) {
    app.add_option_function<std::int64_t>(
           "-n,--lights", [&o](std::int64_t n) { o.lights = static_cast<std::size_t>(n); },
           "Number of lights N")
        ->default_str(std::to_string(o.lights))
        ->check(lightCount());
  }
  if (which.method) {
    addEnumOption(app, "--method", o.method, methodNames(),
                  "Inverse transform, or median cut");
  }
  if (which.pattern) {
    addEnumOption(app, "--pattern", o.pattern, patternNames(),
                  "Sample pattern of the inverse transforms");
  }
  if (which.weights) {
    addEnumOption(app, "--weights", o.weighting, weightingNames(),
                  "equal: every light carries 1/N of the power (the progressive list); cells: "
                  "the first N positions, each light given the power of its spherical Voronoi "
                  "cell (power conserved exactly; the list of N is not a prefix of 2N's)");
  }
  if (which.cellDirection) {
    addEnumOption(app, "--cell-direction", o.cellDirection, cellDirectionNames(),
                  "With --weights cells: centroid (the cell's power-weighted mean direction) or "
                  "sampled (keep the sampled position)");
  }
  if (which.filter) {
    addEnumOption(app, "--filter", o.filter, filterChoiceNames(),
                  "Sequences: temporal filter (fir: the paper's taps at 21 fps, a "
                  "Parks-McClellan design at other rates)");
  }
  if (which.fps) {
    app.add_option("--fps", o.fps, "Sequences: frame rate of the input, Hz (0 < F <= 1000)")
        ->capture_default_str()
        ->check(CLI::Validator(
            [](std::string& text) -> std::string {
              double f = 0.0;
              if (!CLI::detail::lexical_cast(text, f) || !std::isfinite(f) || !(f > 0.0) ||
                  f > 1000.0) {
                return "'" + text + "' is not a frame rate in (0, 1000] Hz";
              }
              return {};
            },
            "(0, 1000]", "fps"));
  }
  if (which.polar) addPolarOption(app, o.polar);
}

}  // namespace ls::cli
