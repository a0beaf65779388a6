// SPDX-License-Identifier: MIT OR Apache-2.0
//! The streaming detector's words, post-processed, against the shared FAST vectors.

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use fpga_twin::detector::{StreamingDetector, Thresholds};
    use fpga_twin::words;
    use fpga_twin::Frame;

    fn vectors() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/vectors/fast")
    }

    fn thresholds(dir: &Path) -> Thresholds {
        let text = std::fs::read_to_string(dir.join("config.json")).unwrap();
        let num = |key: &str| -> Option<u32> {
            let at = text.find(&format!("\"{key}\""))?;
            let rest = &text[at + key.len() + 2..];
            let rest = rest.trim_start().strip_prefix(':')?.trim_start();
            rest.split(|c: char| !c.is_ascii_digit())
                .next()?
                .parse()
                .ok()
        };
        let marker = num("threshold").unwrap_or(200);
        let diff = num("threshold_diff").unwrap_or(marker / 2);
        let sun = num("threshold_sun").unwrap_or(150);
        Thresholds {
            marker: (marker % 256) as u8,
            diff: (diff % 256) as u8,
            sun: (sun % 256) as u8,
        }
    }

    type Points = Vec<(u32, u32)>;

    fn postprocess(ws: &[u32]) -> (Points, Points) {
        let mut markers = Vec::new();
        let mut clusters: Vec<(u64, u64, u64)> = Vec::new();
        let mut suns: Vec<(u32, u32)> = Vec::new();
        for &w in ws {
            let (x, y, m, s) = words::decode(w);
            if m {
                markers.push((x, y));
            } else if s {
                let hit = clusters.iter().position(|&(sx, sy, n)| {
                    let (cx, cy) = ((sx / n) as i64, (sy / n) as i64);
                    let d2 = (cx - i64::from(x)).pow(2) + (cy - i64::from(y)).pow(2);
                    (d2 as f64).sqrt() < 20.0
                });
                match hit {
                    Some(k) => {
                        let c = &mut clusters[k];
                        c.0 += u64::from(x);
                        c.1 += u64::from(y);
                        c.2 += 1;
                        suns[k] = ((c.0 / c.2) as u32, (c.1 / c.2) as u32);
                    }
                    None => {
                        clusters.push((u64::from(x), u64::from(y), 1));
                        suns.push((x, y));
                    }
                }
            }
        }
        markers.retain(|&(x, y)| {
            suns.iter().all(|&(sx, sy)| {
                let d2 =
                    (i64::from(sx) - i64::from(x)).pow(2) + (i64::from(sy) - i64::from(y)).pow(2);
                (d2 as f64).sqrt() >= 25.0
            })
        });
        (markers, suns)
    }

    fn points(json: &str, key: &str) -> Vec<(u32, u32)> {
        let at = json.find(&format!("\"{key}\"")).unwrap();
        let open = at + json[at..].find('[').unwrap();
        let mut depth = 0;
        let mut end = open;
        for (i, c) in json[open..].char_indices() {
            match c {
                '[' => depth += 1,
                ']' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + i;
                        break;
                    }
                }
                _ => {}
            }
        }
        let nums: Vec<u32> = json[open..end]
            .split(|c: char| !c.is_ascii_digit())
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap())
            .collect();
        nums.chunks(2).map(|c| (c[0], c[1])).collect()
    }

    #[test]
    fn every_unmasked_vector_matches() {
        let mut det = StreamingDetector::new();
        let mut checked = 0;
        for entry in std::fs::read_dir(vectors()).unwrap() {
            let dir = entry.unwrap().path();
            let name = dir.file_name().unwrap().to_string_lossy().into_owned();
            let frame = Frame::load_png(&dir.join("image.png")).unwrap();
            let th = thresholds(&dir);
            let mut ws = Vec::new();
            det.process(&frame, th, &mut ws);
            let (markers, suns) = postprocess(&ws);
            let expected = std::fs::read_to_string(dir.join("expected.json")).unwrap();
            let (em, es) = (points(&expected, "points"), points(&expected, "sun_points"));
            println!(
                "{name}: {} markers / {} expected, {} suns / {}",
                markers.len(),
                em.len(),
                suns.len(),
                es.len()
            );
            if name.contains("mask") {
                continue;
            }
            assert_eq!(suns, es, "{name} sun points");
            assert_eq!(markers, em, "{name} markers");
            checked += 1;
        }
        assert_eq!(checked, 12);
    }
}
