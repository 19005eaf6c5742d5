//! The command line of `mecha10-bench`: `<suite> [--json] [--load <threads>]`.

/// What `--help` and a usage error print.
pub const USAGE: &str =
    "usage: mecha10-bench <pubsub|bt|sim|vision|record|all> [--json] [--load <threads>]

Prints one JSON object per suite (pretty-printed without --json).

  --json              one line of JSON per suite
  --load <threads>    for the whole run, keep <threads> CPU-bound threads busy in a child
                      process, standing in for another process compiling on the machine;
                      the report's \"load\" says it was on and what CPU time it took";

/// The most busy threads `--load` starts.
const MAX_LOAD_THREADS: usize = 256;

/// A parsed command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BenchArgs {
    /// The suite to run, as named on the command line (checked by the caller).
    pub suite: String,
    /// `--json`: one line per suite.
    pub json: bool,
    /// `--load <threads>`: busy threads kept running for the whole run; 0 without it.
    pub load_threads: usize,
    /// `--help` or `-h`.
    pub help: bool,
}

impl BenchArgs {
    /// Parses the arguments after the program name; a usage error says what is wrong.
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let mut suites = Vec::new();
        let (mut json, mut help, mut load_threads) = (false, false, 0);
        let mut rest = args.iter();
        while let Some(arg) = rest.next() {
            match arg.as_str() {
                "--json" => json = true,
                "--help" | "-h" => help = true,
                "--load" => load_threads = load_count(rest.next().map(String::as_str))?,
                a if a.starts_with("--load=") => {
                    load_threads = load_count(a.strip_prefix("--load="))?;
                }
                a if a.starts_with('-') => return Err(format!("unknown option `{a}`")),
                suite => suites.push(suite.to_string()),
            }
        }
        if help {
            return Ok(Self {
                suite: String::new(),
                json,
                load_threads,
                help,
            });
        }
        match <[String; 1]>::try_from(suites) {
            Ok([suite]) => Ok(Self {
                suite,
                json,
                load_threads,
                help,
            }),
            Err(suites) if suites.is_empty() => Err("no suite given".into()),
            Err(suites) => Err(format!("one suite at a time, not {}", suites.join(" "))),
        }
    }
}

fn load_count(value: Option<&str>) -> Result<usize, String> {
    let value = value.ok_or("`--load` needs a number of threads, e.g. `--load 2`")?;
    match value.parse::<usize>() {
        Ok(n) if (1..=MAX_LOAD_THREADS).contains(&n) => Ok(n),
        _ => Err(format!(
            "`--load {value}`: the number of busy threads is 1 to {MAX_LOAD_THREADS}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(line: &str) -> Result<BenchArgs, String> {
        let args: Vec<String> = line.split_whitespace().map(String::from).collect();
        BenchArgs::parse(&args)
    }

    #[test]
    fn a_suite_alone_runs_pretty_without_load() {
        let args = parse("pubsub").expect("parses");
        assert_eq!(args.suite, "pubsub");
        assert!(!args.json && !args.help);
        assert_eq!(args.load_threads, 0);
    }

    #[test]
    fn load_takes_its_count_as_the_next_argument_or_after_an_equals_sign() {
        assert_eq!(
            parse("pubsub --json --load 2")
                .expect("parses")
                .load_threads,
            2
        );
        assert_eq!(parse("--load=3 pubsub").expect("parses").load_threads, 3);
        assert!(parse("pubsub --load 2 --json").expect("parses").json);
    }

    #[test]
    fn a_load_without_a_sensible_count_is_a_usage_error() {
        assert!(parse("pubsub --load")
            .unwrap_err()
            .contains("needs a number"));
        assert!(parse("pubsub --load 0").unwrap_err().contains("1 to 256"));
        assert!(parse("pubsub --load two").unwrap_err().contains("1 to 256"));
        // A suite name after --load is taken as its count, not as the suite.
        assert!(parse("--load pubsub").is_err());
    }

    #[test]
    fn one_suite_and_known_options_only() {
        assert_eq!(parse("").unwrap_err(), "no suite given");
        assert!(parse("pubsub bt")
            .unwrap_err()
            .contains("one suite at a time"));
        assert!(parse("pubsub --jsn")
            .unwrap_err()
            .contains("unknown option `--jsn`"));
        assert!(parse("--help").expect("parses").help);
    }
}
