//! Latency histograms (HdrHistogram) recorded allocation-free in the loops,
//! written as HdrHistogram's percentile-distribution text (`.hgrm`, values in
//! µs) that the HdrHistogram plotter and `balbot` itself read back.

use hdrhistogram::Histogram;
use std::fmt::Write as _;
use std::path::Path;

/// Highest latency a histogram holds [ns]; larger values saturate.
pub const MAX_TRACKABLE_NS: u64 = 60_000_000_000;
/// Significant decimal digits (0.1 % resolution).
pub const SIGNIFICANT_DIGITS: u8 = 3;
/// `.hgrm` values are in µs: ns ÷ 1000.
const NS_PER_UNIT: f64 = 1000.0;
/// Rows per halving of the distance to 100 %, as HdrHistogram's tools default.
const TICKS_PER_HALF_DISTANCE: u32 = 5;

/// One latency histogram, preallocated: `record_ns` never allocates.
#[derive(Debug, Clone)]
pub struct Latency {
    hist: Histogram<u64>,
}

impl Default for Latency {
    fn default() -> Self {
        Self::new()
    }
}

/// The percentiles reported everywhere [ns].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50_ns: u64,
    pub p90_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub p9999_ns: u64,
    pub max_ns: u64,
    pub mean_ns: f64,
}

impl Percentiles {
    /// p50, p90, p99, p99.9, p99.99, max in µs with two decimals: the columns
    /// of every latency table balbot prints.
    pub fn us_columns(&self) -> [String; 6] {
        [self.p50_ns, self.p90_ns, self.p99_ns, self.p999_ns, self.p9999_ns, self.max_ns].map(us)
    }
}

impl Latency {
    pub fn new() -> Self {
        // Bounds are constants within HdrHistogram's limits: this cannot fail.
        let hist = Histogram::new_with_bounds(1, MAX_TRACKABLE_NS, SIGNIFICANT_DIGITS).expect("valid bounds");
        Self { hist }
    }

    /// Record one value [ns]; beyond the range it saturates, never fails.
    #[inline]
    pub fn record_ns(&mut self, ns: u64) {
        self.hist.saturating_record(ns);
    }

    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    pub fn percentiles(&self) -> Percentiles {
        let h = &self.hist;
        if h.is_empty() {
            return Percentiles::default();
        }
        Percentiles {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            p9999_ns: h.value_at_quantile(0.9999),
            max_ns: h.max(),
            mean_ns: h.mean(),
        }
    }

    /// The percentile distribution in HdrHistogram's text format.
    pub fn to_hgrm(&self) -> String {
        let h = &self.hist;
        let mut out = String::new();
        let _ = writeln!(out, "{:>12} {:>14} {:>10} {:>14}\n", "Value", "Percentile", "TotalCount", "1/(1-Percentile)");
        let mut total = 0u64;
        if !h.is_empty() {
            for v in h.iter_quantiles(TICKS_PER_HALF_DISTANCE) {
                total += v.count_since_last_iteration();
                let value = h.highest_equivalent(v.value_iterated_to()) as f64 / NS_PER_UNIT;
                let q = v.quantile_iterated_to();
                if q < 1.0 {
                    let _ = writeln!(out, "{value:12.3} {q:2.12} {total:10} {:14.2}", 1.0 / (1.0 - q));
                } else {
                    let _ = writeln!(out, "{value:12.3} {q:2.12} {total:10}");
                }
            }
        }
        let (mean, sd, max) = if h.is_empty() {
            (0.0, 0.0, 0.0)
        } else {
            (h.mean() / NS_PER_UNIT, h.stdev() / NS_PER_UNIT, h.highest_equivalent(h.max()) as f64 / NS_PER_UNIT)
        };
        let _ = writeln!(out, "#[Mean    = {mean:12.3}, StdDeviation   = {sd:12.3}]");
        let _ = writeln!(out, "#[Max     = {max:12.3}, Total count    = {:12}]", h.len());
        let _ = writeln!(out, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), h.distinct_values());
        out
    }

    pub fn write_hgrm(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_hgrm())
    }

    /// The histogram itself, in HdrHistogram's V2 encoding (`.hdr`), so runs
    /// of several processes or sessions can be merged exactly.
    pub fn write_hdr(&self, path: &Path) -> std::io::Result<()> {
        use hdrhistogram::serialization::Serializer as _;
        let mut bytes = Vec::new();
        hdrhistogram::serialization::V2Serializer::new()
            .serialize(&self.hist, &mut bytes)
            .map_err(|e| std::io::Error::other(format!("{}: {e:?}", path.display())))?;
        std::fs::write(path, bytes)
    }

    /// A `.hdr` file read back.
    pub fn read_hdr(path: &Path) -> std::io::Result<Self> {
        let bytes = std::fs::read(path)?;
        let hist: Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
            .deserialize(&mut bytes.as_slice())
            .map_err(|e| std::io::Error::other(format!("{}: not a V2 histogram: {e:?}", path.display())))?;
        let mut merged = Self::new();
        merged.add(&Self { hist });
        Ok(merged)
    }

    /// Add every value of `other` (saturating at the range, like `record_ns`).
    pub fn add(&mut self, other: &Latency) {
        for v in other.hist.iter_recorded() {
            let _ = self.hist.record_n(v.value_iterated_to().min(MAX_TRACKABLE_NS), v.count_at_value());
        }
    }
}

/// An `.hgrm` file read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Hgrm {
    /// (value [µs], percentile 0..=1, cumulative count) per row.
    pub rows: Vec<(f64, f64, u64)>,
    pub mean_us: f64,
    pub max_us: f64,
    pub total_count: u64,
}

#[derive(Debug, thiserror::Error)]
#[error("not an .hgrm percentile distribution: {0}")]
pub struct HgrmError(String);

impl Hgrm {
    pub fn parse(text: &str) -> Result<Self, HgrmError> {
        let mut lines = text.lines();
        let header = lines.next().ok_or_else(|| HgrmError("empty".into()))?;
        if !header.contains("Value") || !header.contains("Percentile") {
            return Err(HgrmError(format!("bad header `{header}`")));
        }
        let (mut rows, mut mean_us, mut max_us, mut total_count) = (Vec::new(), None, None, None);
        let field = |line: &str, key: &str| -> Option<String> {
            let rest = &line[line.find(key)? + key.len()..];
            let rest = rest.trim_start().strip_prefix('=')?;
            Some(rest.split([',', ']']).next()?.trim().to_string())
        };
        for line in lines.filter(|l| !l.trim().is_empty()) {
            if line.starts_with("#[") {
                if let Some(v) = field(line, "Mean") {
                    mean_us = v.parse().ok();
                }
                if let Some(v) = field(line, "Max") {
                    max_us = v.parse().ok();
                }
                if let Some(v) = field(line, "Total count") {
                    total_count = v.parse().ok();
                }
                continue;
            }
            let cols: Vec<&str> = line.split_whitespace().collect();
            let parse = || -> Option<(f64, f64, u64)> {
                Some((cols.first()?.parse().ok()?, cols.get(1)?.parse().ok()?, cols.get(2)?.parse().ok()?))
            };
            rows.push(parse().ok_or_else(|| HgrmError(format!("bad row `{line}`")))?);
        }
        Ok(Self {
            rows,
            mean_us: mean_us.ok_or_else(|| HgrmError("no Mean".into()))?,
            max_us: max_us.ok_or_else(|| HgrmError("no Max".into()))?,
            total_count: total_count.ok_or_else(|| HgrmError("no Total count".into()))?,
        })
    }

    pub fn read(path: &Path) -> Result<Self, HgrmError> {
        let text = std::fs::read_to_string(path).map_err(|e| HgrmError(format!("{}: {e}", path.display())))?;
        Self::parse(&text).map_err(|e| HgrmError(format!("{}: {}", path.display(), e.0)))
    }
}

/// A process's `*-stats.toml`: its counters `S`, the percentiles of each
/// histogram [ns] and what real-time set-up took effect.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StatsFile<S> {
    pub realtime: String,
    pub stats: S,
    pub latency: std::collections::BTreeMap<String, Percentiles>,
}

impl<S: serde::Serialize + serde::de::DeserializeOwned> StatsFile<S> {
    pub fn new(realtime: &str, stats: S, histograms: &[(&str, &Latency)]) -> Self {
        let latency = histograms.iter().map(|(name, l)| (name.to_string(), l.percentiles())).collect();
        Self { realtime: realtime.to_string(), stats, latency }
    }

    pub fn read(path: &Path) -> std::io::Result<Self> {
        toml::from_str(&std::fs::read_to_string(path)?).map_err(std::io::Error::other)
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, toml::to_string(self).map_err(std::io::Error::other)?)
    }
}

fn us(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1000.0)
}

/// A fixed-width table of percentiles in µs, one row per histogram.
/// Where a process's after-loop files go, by name.
#[derive(Debug, Clone, Copy)]
pub struct RunFiles<'a> {
    pub stats_toml: &'a str,
    pub report_txt: &'a str,
}

/// What a process writes after its loop, into `dir`: each histogram
/// (name, file, histogram) as `.hgrm` to read and `.hdr` to merge, the
/// stats file with their percentiles, and the latency table.
pub fn write_after_loop<S: serde::Serialize + serde::de::DeserializeOwned>(
    dir: &Path,
    files: RunFiles,
    rt: &str,
    stats: S,
    histograms: &[(&str, &str, &Latency)],
    latency_table: &str,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (_, file, hist) in histograms {
        hist.write_hgrm(&dir.join(file))?;
        hist.write_hdr(&dir.join(file).with_extension("hdr"))?;
    }
    let named: Vec<(&str, &Latency)> = histograms.iter().map(|(n, _, h)| (*n, *h)).collect();
    StatsFile::new(rt, stats, &named).write(&dir.join(files.stats_toml))?;
    std::fs::write(dir.join(files.report_txt), latency_table)
}

pub fn table(rows: &[(&str, Percentiles)]) -> String {
    let width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(0).max(9);
    let mut out = format!(
        "{:<width$} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}\n",
        "histogram [us]", "p50", "p90", "p99", "p99.9", "p99.99", "max", "count"
    );
    for (name, p) in rows {
        let cols: String = p.us_columns().iter().map(|c| format!(" {c:>9}")).collect();
        let _ = writeln!(out, "{name:<width$}{cols} {:>10}", p.count);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hgrm_round_trips_and_counts() {
        let mut l = Latency::new();
        for i in 1..=10_000u64 {
            l.record_ns(i * 100);
        }
        let p = l.percentiles();
        assert_eq!(p.count, 10_000);
        assert!((p.p50_ns as f64 - 500_000.0).abs() / 500_000.0 < 0.002);
        let parsed = Hgrm::parse(&l.to_hgrm()).unwrap();
        assert_eq!(parsed.total_count, 10_000);
        assert_eq!(parsed.rows.last().unwrap().2, 10_000);
        assert!((parsed.max_us - 1000.0).abs() < 1.0, "{}", parsed.max_us);
        assert!(parsed.rows.windows(2).all(|w| w[0].1 <= w[1].1 && w[0].2 <= w[1].2));
    }

    #[test]
    fn hdr_files_round_trip_and_merge() {
        let dir = tempfile::tempdir().unwrap();
        let (mut a, mut b) = (Latency::new(), Latency::new());
        (1..=1000u64).for_each(|i| a.record_ns(i * 1000));
        (1..=3000u64).for_each(|i| b.record_ns(i * 7));
        a.write_hdr(&dir.path().join("a.hdr")).unwrap();
        let back = Latency::read_hdr(&dir.path().join("a.hdr")).unwrap();
        assert_eq!(back.percentiles(), a.percentiles());
        let mut merged = back;
        merged.add(&b);
        assert_eq!(merged.count(), 4000);
        assert_eq!(merged.percentiles().max_ns, a.percentiles().max_ns);
        std::fs::write(dir.path().join("bad.hdr"), b"not a histogram").unwrap();
        assert!(Latency::read_hdr(&dir.path().join("bad.hdr")).is_err());
    }

    #[test]
    fn out_of_range_saturates() {
        let mut l = Latency::new();
        l.record_ns(0);
        l.record_ns(u64::MAX);
        assert_eq!(l.count(), 2);
        assert!(Hgrm::parse("garbage").is_err());
    }
}
