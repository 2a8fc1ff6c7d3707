//! The candidate search against fresh searches and brute force, on a plate of samples under
//! spheres (analytic and faceted).
use super::*;

/// The samples `pts` against `target`, its centre of mass at its geometry origin.
fn st<'a>(pts: &'a [Vec3], target: &'a Target) -> SampleTarget<'a> {
    SampleTarget {
        samples: pts,
        target,
        com: &ORIGIN,
    }
}

const ORIGIN: Vec3 = Vec3::new(0.0, 0.0, 0.0);
use crate::math::exp_so3;

/// A 41 × 41 grid of samples at 1 mm in the plane y = 0, with its grid adjacency.
fn plate() -> (Vec<Vec3>, Vec<Vec<u32>>) {
    let n = 41usize;
    let mut pts = Vec::new();
    let mut nb = Vec::new();
    for i in 0..n {
        for j in 0..n {
            pts.push(Vec3::new(
                (i as f64 - 20.0) * 1e-3,
                0.0,
                (j as f64 - 20.0) * 1e-3,
            ));
            let mut v = Vec::new();
            for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a >= 0 && b >= 0 && a < n as i64 && b < n as i64 {
                    v.push((a as usize * n + b as usize) as u32);
                }
            }
            nb.push(v);
        }
    }
    (pts, nb)
}

/// Along a path that slides and tilts a plate under a sphere while the gap closes to a
/// penetration and opens again (a compartment touching down and lifting off), a search
/// that keeps its candidate list and cluster bounds finds exactly the hits of a fresh
/// search at every pose. The path passes through all three states of the list: empty
/// with cluster bounds (gap > `HOVER`), hovering and touching.
#[test]
fn kept_lists_and_cluster_bounds_find_what_a_fresh_search_finds() {
    let (pts, nb) = plate();
    let radius = 20e-3;
    let target = Target::Sphere {
        centre: Vec3::zeros(),
        radius,
    };
    for smooth in [true, false] {
        let kept = SampleSearch::new(&pts, 50e-6, smooth).with_neighbours(nb.clone());
        let mut kc = SearchCache::default();
        let mut seen_hits = 0;
        let (mut far, mut hovering) = (0, 0);
        for k in 0..400 {
            let t = k as f64 / 399.0;
            // gap from +7 mm down to −40 µm at t = 0.5 and back; sliding ±6 mm; tilting
            let gap = -40e-6 + 7.04e-3 * (2.0 * t - 1.0).powi(2);
            let r = exp_so3(&Vec3::new(
                0.02 * (6.0 * t).sin(),
                0.3 * t,
                0.015 * (4.0 * t).cos(),
            ));
            let slide = Vec3::new(6e-3 * (3.0 * t).sin(), 0.0, 2e-3 * t);
            // the plate's centre sits `gap` below the sphere's bottom, shifted by `slide`
            let rel = Pose {
                r,
                p: Vec3::new(0.0, -radius - gap, 0.0) + slide,
            };
            let fresh = SampleSearch::new(&pts, 50e-6, smooth).with_neighbours(nb.clone());
            let (mut a, mut b) = (Vec::new(), Vec::new());
            kept.hits_into(
                &mut kc,
                &st(&pts, &target),
                &rel,
                &Mat3::identity(),
                HitFilter {
                    window: None,
                    min_depth: -20e-6,
                },
                &mut a,
            );
            fresh.hits_into(
                &mut SearchCache::default(),
                &st(&pts, &target),
                &rel,
                &Mat3::identity(),
                HitFilter {
                    window: None,
                    min_depth: -20e-6,
                },
                &mut b,
            );
            let key = |h: &Vec<Hit>| {
                h.iter()
                    .map(|x| (x.idx, x.depth.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(
                key(&a),
                key(&b),
                "smooth {smooth}, pose {k} (gap {gap:.2e} m)"
            );
            seen_hits += a.len();
            let cache = &kc;
            far += (!cache.cluster_lb.is_empty()) as usize;
            hovering += (a.is_empty() && !cache.candidates.is_empty()) as usize;
        }
        // the path does touch down, hover and lift off beyond `HOVER`
        assert!(seen_hits > 100, "{seen_hits}");
        assert!(far > 20 && hovering > 100, "far {far}, hovering {hovering}");
    }
}

/// The smallest flat signed distance of the samples at `rel`, by the hierarchy from every
/// sample (distances beyond 5 mm unresolved).
fn brute_clearance(pts: &[Vec3], sdf: &crate::geometry::query::MeshSdf, rel: &Pose) -> f64 {
    pts.iter()
        .filter_map(|x| sdf.query(&rel.apply(x), 5e-3, None, false))
        .map(|q| q.sd)
        .fold(f64::INFINITY, f64::min)
}

/// A sphere of `radius` (m) faceted by `n_lat` latitude and 2 `n_lat` longitude steps, as a
/// mesh target (and its distance structure, for brute-force checks).
fn faceted_sphere(
    radius: f64,
    n_lat: usize,
) -> (std::sync::Arc<crate::geometry::query::MeshSdf>, Target) {
    let mesh = crate::geometry::primitives::ellipsoid_mesh(Vec3::repeat(radius), n_lat, 2 * n_lat);
    let sdf = std::sync::Arc::new(crate::geometry::query::MeshSdf::new(mesh, 60.0));
    (sdf.clone(), Target::Mesh(sdf))
}

/// Against a mesh (whose queries are bounded on both sides of the surface) a kept list
/// holds the samples deeper than the skin too: a plate pressed 0.3 mm into a faceted
/// sphere (six times the skin; facets ≈ 0.5 mm) and slid under it finds
/// every sample a brute-force scan of all samples finds, with the same depths, at every
/// pose.
#[test]
fn kept_lists_hold_samples_deeper_than_the_skin() {
    let (pts, nb) = plate();
    let radius = 20e-3;
    let (sdf, target) = faceted_sphere(radius, 120);
    let skin = 50e-6;
    let kept = SampleSearch::new(&pts, skin, true).with_neighbours(nb);
    let mut kc = SearchCache::default();
    let mut deepest = 0.0f64;
    for k in 0..120 {
        let t = k as f64 / 119.0;
        // pressing in to 0.3 mm at t = 0.5 while sliding 4 mm and tilting
        let gap = -0.3e-3 + 0.5e-3 * (2.0 * t - 1.0).powi(2);
        let r = exp_so3(&Vec3::new(0.01 * (5.0 * t).sin(), 0.2 * t, 0.01));
        let rel = Pose {
            r,
            p: Vec3::new(4e-3 * t - 2e-3, -radius - gap, 1e-3 * t),
        };
        let mut hits = Vec::new();
        kept.hits_into(
            &mut kc,
            &st(&pts, &target),
            &rel,
            &Mat3::identity(),
            HitFilter {
                window: None,
                min_depth: -20e-6,
            },
            &mut hits,
        );
        let got: Vec<(u32, u64)> = hits.iter().map(|h| (h.idx, h.depth.to_bits())).collect();
        // brute force: every sample, queried from scratch
        let want: Vec<(u32, u64)> = pts
            .iter()
            .enumerate()
            .filter_map(|(i, x)| {
                let q = sdf.query(&rel.apply(x), 1e-3, None, true)?;
                (-q.sd > -20e-6).then_some((i as u32, (-q.sd).to_bits()))
            })
            .collect();
        let idx = |v: &[(u32, u64)]| v.iter().map(|h| h.0).collect::<Vec<_>>();
        assert_eq!(idx(&got), idx(&want), "pose {k} (gap {gap:.2e} m)");
        for (a, b) in got.iter().zip(&want) {
            let (da, db) = (f64::from_bits(a.1), f64::from_bits(b.1));
            // the walk and the hierarchy may settle on neighbouring faces of one edge
            assert!(
                (da - db).abs() < 1e-9,
                "pose {k}, sample {}: {da} vs {db}",
                a.0
            );
            deepest = deepest.max(da);
        }
    }
    assert!(deepest > 0.25e-3, "{deepest}");
}

/// The clearance stays exact (to the walk's settling on one of an edge's faces) when the
/// search keeps state: a hovering list or a far contact's cluster bounds, from a search
/// at a nearby pose. A plate approaches a faceted sphere from 7 mm clear to 0.3 mm deep,
/// sliding and tilting; at each pose the hits are searched, then the clearance is asked a
/// little and well further along the path, against a brute-force minimum over all samples,
/// for bounds above and below the answer. Fails if either shortcut trusts a bound it should
/// not (checked by inflating the list's margin by 3 mm or halving the cluster bounds'
/// motion allowance) or if a query's reach, which
/// bounds the distance on both sides of the surface, hides a sample deeper than the best
/// clearance found so far.
#[test]
fn clearance_with_a_kept_list_or_cluster_bounds_is_exact() {
    let (pts, nb) = plate();
    let radius = 20e-3;
    let (sdf, target) = faceted_sphere(radius, 60);
    let kept = SampleSearch::new(&pts, 50e-6, true).with_neighbours(nb);
    let mut kc = SearchCache::default();
    let pose = |t: f64| {
        // (deeper, the walk's face is not always the nearest: its answer can be deeper by
        // a fraction of a micrometre at 1 mm in)
        let gap = 7e-3 - 7.3e-3 * t.min(1.0);
        let r = exp_so3(&Vec3::new(
            0.03 * (5.0 * t).sin(),
            0.2 * t,
            0.02 * (3.0 * t).cos(),
        ));
        Pose {
            r,
            p: Vec3::new(4e-3 * (2.0 * t).sin(), -radius - gap, 1e-3 * t),
        }
    };
    let (mut far, mut hovering) = (0, 0);
    for k in 0..120 {
        let t = k as f64 / 119.0;
        let mut hits = Vec::new();
        kept.hits_into(
            &mut kc,
            &st(&pts, &target),
            &pose(t),
            &Mat3::identity(),
            HitFilter {
                window: None,
                min_depth: -20e-6,
            },
            &mut hits,
        );
        // a little and well beyond the list's or the bounds' reach
        for dt in [0.002, 0.03, 0.1, 0.3] {
            let rel = pose(t + dt);
            let exact = brute_clearance(&pts, &sdf, &rel);
            // (distances beyond 5 mm are not resolved)
            if exact > 4.95e-3 {
                continue;
            }
            {
                let c = &kc;
                far += (c.candidates.is_empty() && !c.cluster_lb.is_empty()) as usize;
                hovering += (!c.candidates.is_empty()) as usize;
            }
            for below in [
                f64::INFINITY,
                exact + 1e-4,
                exact + 1e-6,
                exact - 1e-6,
                1e-4,
                -1e-3,
            ] {
                let got = kept.clearance(&mut kc, &st(&pts, &target), &rel, below);
                if exact < below {
                    assert!(
                        (got - exact).abs() < 1e-9,
                        "pose {k} + {dt}, below {below}: {got} vs {exact}"
                    );
                } else {
                    assert!(
                        got >= below - 1e-9,
                        "pose {k} + {dt}, below {below}: {got} (exact {exact})"
                    );
                }
            }
        }
    }
    assert!(far > 10 && hovering > 10, "far {far}, hovering {hovering}");
}

/// The clearance is exact when asked for anything above it and answers at least the bound
/// when asked for less: a plate 1.5 mm under a faceted sphere, tilted, against a
/// brute-force minimum over all samples.
#[test]
fn clearance_is_exact_below_the_bound_and_bounded_above_it() {
    let (pts, _) = plate();
    let radius = 20e-3;
    let (sdf, target) = faceted_sphere(radius, 60);
    let search = SampleSearch::new(&pts, 50e-6, true);
    let mut sc = SearchCache::default();
    let rel = Pose {
        r: exp_so3(&Vec3::new(0.05, 0.1, -0.08)),
        p: Vec3::new(1e-3, -radius - 1.5e-3, -2e-3),
    };
    let exact = brute_clearance(&pts, &sdf, &rel);
    assert!(exact > 1.0e-3 && exact < 1.6e-3, "{exact}");
    for below in [f64::INFINITY, 10e-3, exact + 1e-4] {
        let got = search.clearance(&mut sc, &st(&pts, &target), &rel, below);
        assert!(
            (got - exact).abs() < 1e-12,
            "below {below}: {got} vs {exact}"
        );
    }
    for below in [exact - 1e-6, 0.5e-3, 0.0, -1e-3] {
        let got = search.clearance(&mut sc, &st(&pts, &target), &rel, below);
        assert!(got >= below, "below {below}: {got}");
    }
}

/// A penetration deeper than the clusters' radius is found when only a small clearance is
/// asked for: a query's reach bounds the distance on both sides of the surface, so a
/// cluster centre 2 mm inside answers nothing to a query reaching its radius (1.4 mm) plus
/// the bound, and must be measured again to the full reach. A plate 2 mm into a faceted
/// sphere, against a brute-force minimum (to 2 µm: this deep, the walk's face is not
/// always the nearest).
#[test]
fn clearance_sees_a_penetration_deeper_than_a_cluster() {
    let (pts, _) = plate();
    let radius = 20e-3;
    let (sdf, target) = faceted_sphere(radius, 60);
    let search = SampleSearch::new(&pts, 50e-6, true);
    let mut sc = SearchCache::default();
    let rel = Pose {
        r: exp_so3(&Vec3::new(0.02, 0.1, -0.03)),
        p: Vec3::new(0.5e-3, -radius + 2.0e-3, 1e-3),
    };
    let exact = brute_clearance(&pts, &sdf, &rel);
    assert!(exact < -1.9e-3 && exact > -2.1e-3, "{exact}");
    for below in [1e-4, 1e-6, 0.0, -1e-3] {
        let got = search.clearance(&mut sc, &st(&pts, &target), &rel, below);
        assert!(
            (got - exact).abs() < 2e-6,
            "below {below}: {got} vs {exact}"
        );
    }
}

/// Ordering a list by its samples' indices through the bitset gives what the comparison sort
/// gives, for lists of distinct samples of any size up to all of them (a word boundary, the
/// last partial word, the empty list), with the scratch reused between calls.
#[test]
fn lists_ordered_by_sample_match_the_sort() {
    let mut cache = SearchCache::default();
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as usize
    };
    for (n, len) in [
        (1, 1),
        (64, 64),
        (65, 3),
        (200, 0),
        (3220, 55),
        (3220, 3220),
        (129, 128),
    ] {
        // `len` distinct samples of 0..n in a shuffled order
        let mut all: Vec<u32> = (0..n as u32).collect();
        for i in (1..all.len()).rev() {
            all.swap(i, next() % (i + 1));
        }
        let mut list: Vec<(u32, u32, f64)> = all[..len]
            .iter()
            .map(|&i| (i, i.wrapping_mul(7), i as f64 * 0.5))
            .collect();
        let mut want = list.clone();
        want.sort_unstable_by_key(|c| c.0);
        order_by_sample(&mut list, n, &mut cache);
        assert_eq!(list, want, "n {n}, len {len}");
    }
}

/// A region of contact that appears apart from the list: a plate touching one sphere tilts,
/// in small steps, about that contact until a second sphere 24 mm away touches it too. The
/// flood fill follows the first region only; with the island guard the kept search finds
/// exactly the hits of a fresh search at every pose, the second region included.
#[test]
fn the_island_guard_finds_a_region_of_contact_apart_from_the_list() {
    use crate::geometry::primitives::ellipsoid_mesh;
    let (pts, nb) = plate();
    let r = 10e-3;
    let mut mesh = ellipsoid_mesh(Vec3::new(r, r, r), 48, 96);
    let a = mesh.transformed(&Mat3::identity(), &Vec3::new(-12e-3, r - 30e-6, 0.0));
    let b = mesh.transformed(&Mat3::identity(), &Vec3::new(12e-3, r + 1e-3, 0.0));
    mesh = a;
    mesh.append(&b);
    let target = Target::Mesh(std::sync::Arc::new(crate::geometry::query::MeshSdf::new(
        mesh, 30.0,
    )));
    for guarded in [true, false] {
        let mut kept = SampleSearch::new(&pts, 50e-6, false).with_neighbours(nb.clone());
        if guarded {
            kept = kept.with_island_guard();
        }
        let mut kc = SearchCache::default();
        let (mut differ, mut second) = (0, 0);
        for k in 0..120 {
            // tilting about the z axis through the first contact (x = −12 mm): the far side rises
            let theta = 0.0005 * k as f64;
            let rot = exp_so3(&Vec3::new(0.0, 0.0, theta));
            let pivot = Vec3::new(-12e-3, 0.0, 0.0);
            let rel = Pose {
                r: rot,
                p: pivot - rot * pivot,
            };
            let filter = HitFilter {
                window: None,
                min_depth: 0.0,
            };
            let (mut got, mut want) = (Vec::new(), Vec::new());
            kept.hits_into(
                &mut kc,
                &st(&pts, &target),
                &rel,
                &Mat3::identity(),
                filter,
                &mut got,
            );
            SampleSearch::new(&pts, 50e-6, false)
                .with_neighbours(nb.clone())
                .hits_into(
                    &mut SearchCache::default(),
                    &st(&pts, &target),
                    &rel,
                    &Mat3::identity(),
                    filter,
                    &mut want,
                );
            // the same samples, their depths to rounding (a candidate's walk may end on the
            // other face of an edge its closest point lies on)
            let same = got.len() == want.len()
                && got
                    .iter()
                    .zip(&want)
                    .all(|(g, w)| g.idx == w.idx && (g.depth - w.depth).abs() < 1e-15);
            differ += usize::from(!same);
            second += usize::from(want.iter().any(|h| pts[h.idx as usize].x > 0.0));
            if guarded {
                assert!(same, "pose {k}: {got:?} against {want:?}");
            }
        }
        // the second sphere does touch, over the last poses
        assert!(second > 20, "{second} poses with the second contact");
        eprintln!("guarded {guarded}: {differ} poses differ");
    }
}

/// A solver's diverging trial can pose the plate at infinity with a NaN rotation between two
/// ordinary evaluations. Once the list is empty with cluster bounds (the plate 7 mm below the
/// sphere), a bound carried through such a pose (∞ − ∞ = NaN) would fail every test quietly
/// and keep the clusters out of the search for good; the search must instead find nothing
/// there, forget its cache, and at the touching pose after it find exactly what a fresh
/// search finds (hits and clearance).
#[test]
fn a_pose_at_infinity_does_not_hide_the_contact_after_it() {
    let (pts, nb) = plate();
    let radius = 20e-3;
    let target = Target::Sphere {
        centre: Vec3::zeros(),
        radius,
    };
    let below = |gap: f64| Pose {
        r: Mat3::identity(),
        p: Vec3::new(0.3e-3, -radius - gap, 0.2e-3),
    };
    let wild = Pose {
        r: Mat3::from_element(f64::NAN),
        p: Vec3::repeat(f64::INFINITY),
    };
    let filter = HitFilter {
        window: None,
        min_depth: -20e-6,
    };
    let search = SampleSearch::new(&pts, 50e-6, true).with_neighbours(nb);
    let hits = |cache: &mut SearchCache, rel: &Pose| {
        let mut h = Vec::new();
        search.hits_into(
            cache,
            &st(&pts, &target),
            rel,
            &Mat3::identity(),
            filter,
            &mut h,
        );
        h.iter()
            .map(|x| (x.idx, x.depth.to_bits()))
            .collect::<Vec<_>>()
    };
    let mut kept = SearchCache::default();
    assert!(hits(&mut kept, &below(7e-3)).is_empty());
    assert!(
        !kept.cluster_lb.is_empty(),
        "the far plate keeps cluster bounds"
    );
    assert!(hits(&mut kept, &wild).is_empty());
    assert!(search
        .clearance(&mut kept, &st(&pts, &target), &wild, f64::INFINITY)
        .is_nan());
    assert!(hits(&mut kept, &below(7e-3)).is_empty());
    let touching = below(-40e-6);
    let want = hits(&mut SearchCache::default(), &touching);
    assert!(want.len() >= 5, "{} hits", want.len());
    assert_eq!(hits(&mut kept, &touching), want);
    let fresh_clearance = search.clearance(
        &mut SearchCache::default(),
        &st(&pts, &target),
        &touching,
        f64::INFINITY,
    );
    let kept_clearance = search.clearance(&mut kept, &st(&pts, &target), &touching, f64::INFINITY);
    assert_eq!(kept_clearance.to_bits(), fresh_clearance.to_bits());
    // the sample nearest the sphere's axis, 0.3 mm and 0.2 mm off it
    let nearest = (0.13e-6 + (radius - 40e-6f64).powi(2)).sqrt() - radius;
    assert!(
        (fresh_clearance - nearest).abs() < 1e-12,
        "{fresh_clearance} m against {nearest} m"
    );
}
