// skid-view's page (docs/view.md, "The page"): one WebSocket to skid-view (/ws) that carries
// the daemon's status at the Watch rate; a canvas map and strips drawn with plain canvas code
// (no library, no network beyond skid-view itself). window.skidView exposes the map's
// coordinate mapping and the state, so that tests and the console can read what is drawn.
'use strict';
(function () {
  const COLORS = {
    reference: 'rgb(0, 80, 255)',  // the reference trail (tests look for this colour)
    referencePoint: 'rgb(0, 30, 120)',
    estimate: 'rgb(255, 140, 0)',
    plan: 'rgb(0, 160, 80)',
    footprint: 'rgb(40, 40, 40)',
    grid: 'rgb(230, 230, 230)',
    series: ['rgb(200, 0, 120)', 'rgb(0, 140, 200)', 'rgb(120, 80, 0)', 'rgb(90, 90, 90)'],
    bound: 'rgb(150, 150, 150)',
    overrun: 'rgb(220, 0, 0)',
  };
  const STRIP_WINDOW_MS = 60000;
  const TRAIL_MAX_POINTS = 20000;
  const TRAIL_SPACING_M = 0.05;
  const BASE_SPAN_M = 24;  // the map's shorter side at zoom 1

  const state = {
    footprint: { length_m: 3.7, width_m: 2.3 },
    daemon: '-',
    mission: null,
    referenceTrail: [],
    estimateTrail: [],
    plan: [],
    status: null,
    link: null,
    socketOpen: false,
    socketDownSinceMs: Date.now(),
    zoom: 1,
    center: [0, 0],
    frozen: false,  // the map held still (the freeze button): neither redrawn nor recentred
    messages: 0,
    samples: [],  // {t_ms, s} for the strips
  };

  const $ = (id) => document.getElementById(id);
  const map = $('map');

  function scalePxPerM() {
    const w = map.clientWidth || map.width, h = map.clientHeight || map.height;
    return (Math.min(w, h) / BASE_SPAN_M) * state.zoom;
  }

  // World (map frame, metres, y up) to canvas CSS pixels (y down), centred on the platform.
  function worldToPixel(x, y) {
    const w = map.clientWidth || map.width, h = map.clientHeight || map.height;
    const s = scalePxPerM();
    return [w / 2 + (x - state.center[0]) * s, h / 2 - (y - state.center[1]) * s];
  }
  function pixelToWorld(px, py) {
    const w = map.clientWidth || map.width, h = map.clientHeight || map.height;
    const s = scalePxPerM();
    return [state.center[0] + (px - w / 2) / s, state.center[1] - (py - h / 2) / s];
  }

  function fmt(v, digits, unit) {
    if (v === null || v === undefined || !Number.isFinite(v)) return '-';
    return v.toFixed(digits) + (unit ? ' ' + unit : '');
  }
  function utc(ms) { return new Date(ms).toISOString().substring(11, 19) + ' UTC'; }
  function setText(id, text) { const e = $(id); if (e && e.textContent !== text) e.textContent = text; }

  function pushTrail(trail, x, y) {
    if (!Number.isFinite(x) || !Number.isFinite(y)) return;
    const last = trail[trail.length - 1];
    if (last && Math.hypot(x - last[0], y - last[1]) < TRAIL_SPACING_M) return;
    trail.push([x, y]);
    if (trail.length > TRAIL_MAX_POINTS) trail.splice(0, trail.length - TRAIL_MAX_POINTS);
  }

  // --- messages ---------------------------------------------------------------------------
  function onStatus(msg) {
    const s = msg.status;
    if (s.mission_id !== state.mission) {  // a new mission: its own trails
      state.mission = s.mission_id;
      state.referenceTrail = [];
      state.estimateTrail = [];
    }
    if (s.mission_id) pushTrail(state.referenceTrail, s.reference_x_m, s.reference_y_m);
    if (s.has_pose) pushTrail(state.estimateTrail, s.estimate_x_m, s.estimate_y_m);
    state.plan = msg.plan || [];
    state.status = s;
    state.link = msg.link;
    const now = Date.now();
    state.samples.push({ t_ms: now, s: s });
    while (state.samples.length && state.samples[0].t_ms < now - STRIP_WINDOW_MS) state.samples.shift();
    if (!state.frozen) {
      if (s.has_pose) state.center = [s.estimate_x_m, s.estimate_y_m];
      else if (s.mission_id) state.center = [s.reference_x_m, s.reference_y_m];
    }
    showFields();
  }

  function onMessage(text) {
    let msg;
    try { msg = JSON.parse(text); } catch (e) { return; }  // not ours: ignored
    state.messages += 1;
    if (msg.type === 'hello') {
      state.footprint = { length_m: msg.footprint_length_m, width_m: msg.footprint_width_m };
      state.daemon = msg.daemon;
      setText('daemon', msg.daemon);
    } else if (msg.type === 'trail') {
      state.mission = msg.mission_id;
      state.referenceTrail = msg.reference || [];
      state.estimateTrail = msg.estimate || [];
    } else if (msg.type === 'status') {
      onStatus(msg);
    } else if (msg.type === 'link') {
      state.link = msg.link;
    }
    showLink();
    scheduleDraw();
  }

  function showFields() {
    const s = state.status;
    if (!s) return;
    setText('mode', s.mode + (s.paused ? ' (paused)' : ''));
    setText('reason', s.reason || '-');
    setText('hold-reason', s.hold_reason || '-');
    setText('mission', s.mission_id || '(none)');
    setText('loaded-mission', s.loaded_mission_id || '-');
    setText('progress', Number.isFinite(s.duration_s) && s.duration_s > 0
      ? fmt(s.trajectory_time_s, 1) + ' / ' + fmt(s.duration_s, 1) + ' s (' + fmt(100 * s.progress, 0) + ' %), ' +
        fmt(s.distance_done_m, 1) + ' m done, ' + fmt(s.distance_left_m, 1) + ' m left'
      : '-');
    setText('eta', s.mission_id ? fmt(s.eta_s, 1, 's') : '-');
    setText('lease', s.lease_held ? 'held by ' + s.lease_holder + ' (expires in ' + fmt(s.lease_expires_in_s, 1, 's') + ')' : 'free');
    setText('gate', s.gate_holding ? 'holding: ' + s.gate_reason + ' (' + fmt(s.gate_position_error_m, 2, 'm') + ', ' +
      fmt(s.gate_heading_error_rad, 3, 'rad') + ')' : 'open');
    setText('cross-track', fmt(s.cross_track_m, 3, 'm'));
    setText('along-track', fmt(s.along_track_m, 3, 'm'));
    setText('heading-error', fmt(s.heading_error_rad, 4, 'rad'));
    setText('wheels', 'cmd ' + fmt(s.command_right_rad_s, 3) + ' / ' + fmt(s.command_left_rad_s, 3) + ', meas ' +
      fmt(s.measured_right_rad_s, 3) + ' / ' + fmt(s.measured_left_rad_s, 3) + ' rad/s');
    setText('cycle-p99', fmt(s.cycle_p99_us, 0, 'µs') + ' (max ' + fmt(s.cycle_max_us, 0, 'µs') + ')');
    setText('overruns', String(s.overruns) + ' of ' + String(s.cycles) + ' cycles');
    setText('last-result', s.last_result || '-');
  }

  function showLink() {
    const notice = $('link');
    let text = '';
    if (!state.socketOpen) {
      text = 'skid-view unreachable since ' + utc(state.socketDownSinceMs) + ' (' +
        Math.round((Date.now() - state.socketDownSinceMs) / 1000) + ' s); reconnecting';
    } else if (state.link && !state.link.connected) {
      text = 'daemon unreachable since ' + utc(state.link.since_unix_ms) + ' (' +
        Math.max(0, Math.round((Date.now() - state.link.since_unix_ms) / 1000)) + ' s): ' + state.link.error;
    }
    if (text) {
      notice.textContent = text;
      notice.hidden = false;
    } else if (!notice.hidden) {
      notice.hidden = true;
      notice.textContent = '';
    }
    document.querySelector('.fields').classList.toggle('stale', Boolean(text));
  }

  // --- drawing ----------------------------------------------------------------------------
  let drawPending = false;
  function scheduleDraw() {
    if (drawPending) return;
    drawPending = true;
    setTimeout(() => { drawPending = false; draw(); }, 0);
  }

  function prepare(canvas) {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    return { ctx, w, h };
  }

  function polyline(ctx, points, color, width, dash) {
    if (points.length < 2) return;
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.setLineDash(dash || []);
    ctx.beginPath();
    for (let i = 0; i < points.length; ++i) {
      const [px, py] = worldToPixel(points[i][0], points[i][1]);
      if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
    }
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function drawMap() {
    const { ctx, w, h } = prepare(map);
    const s = scalePxPerM();
    // A grid every 1, 5 or 10 m depending on the zoom.
    const step = s > 40 ? 1 : s > 10 ? 5 : 10;
    const [x0, y1] = pixelToWorld(0, 0), [x1, y0] = pixelToWorld(w, h);
    ctx.strokeStyle = COLORS.grid;
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
      const [px] = worldToPixel(x, 0);
      ctx.moveTo(px, 0); ctx.lineTo(px, h);
    }
    for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
      const [, py] = worldToPixel(0, y);
      ctx.moveTo(0, py); ctx.lineTo(w, py);
    }
    ctx.stroke();
    setText('scale', 'grid ' + step + ' m, ' + s.toFixed(1) + ' px/m');

    // The reference 6 px wide under the estimate's 2 px: tracking within millimetres puts them
    // on the same pixels, and the reference's edges still show on both sides.
    polyline(ctx, state.referenceTrail, COLORS.reference, 6);
    polyline(ctx, state.estimateTrail, COLORS.estimate, 2);
    polyline(ctx, state.plan, COLORS.plan, 2, [6, 4]);
    const st = state.status;
    if (!st) return;
    if (st.mission_id && Number.isFinite(st.reference_x_m)) {
      const [px, py] = worldToPixel(st.reference_x_m, st.reference_y_m);
      ctx.fillStyle = COLORS.referencePoint;
      ctx.beginPath(); ctx.arc(px, py, 4, 0, 2 * Math.PI); ctx.fill();
    }
    if (st.has_pose && Number.isFinite(st.estimate_x_m)) {
      // The footprint: a rectangle centred on the estimate, its length along the heading, and
      // a line from the centre to the front.
      const a = st.estimate_alpha_rad || 0, c = Math.cos(a), sn = Math.sin(a);
      const hl = state.footprint.length_m / 2, hw = state.footprint.width_m / 2;
      const corners = [[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw], [hl, hw]].map(([u, v]) =>
        [st.estimate_x_m + c * u - sn * v, st.estimate_y_m + sn * u + c * v]);
      polyline(ctx, corners, COLORS.footprint, 2);
      polyline(ctx, [[st.estimate_x_m, st.estimate_y_m], [st.estimate_x_m + c * hl, st.estimate_y_m + sn * hl]],
        COLORS.footprint, 2);
    }
  }

  // One strip: series (functions of a status) against receive time over the last minute, with
  // horizontal bound lines and marks.
  function drawStrip(id, series, bounds, marks) {
    const canvas = $(id);
    const { ctx, w, h } = prepare(canvas);
    const samples = state.samples;
    if (!samples.length) return;
    const now = Date.now();
    let lo = Infinity, hi = -Infinity;
    const take = (v) => { if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } };
    for (const smp of samples) for (const f of series) take(f(smp.s));
    const last = samples[samples.length - 1].s;
    const boundValues = bounds ? bounds(last).filter(Number.isFinite) : [];
    boundValues.forEach(take);
    if (!Number.isFinite(lo)) return;
    if (hi - lo < 1e-6) { lo -= 0.5; hi += 0.5; }
    const pad = 0.08 * (hi - lo);
    lo -= pad; hi += pad;
    const X = (t) => w - ((now - t) / STRIP_WINDOW_MS) * w;
    const Y = (v) => h - ((v - lo) / (hi - lo)) * h;
    if (lo < 0 && hi > 0) {  // the zero line
      ctx.strokeStyle = COLORS.grid; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(0, Y(0)); ctx.lineTo(w, Y(0)); ctx.stroke();
    }
    ctx.strokeStyle = COLORS.bound; ctx.lineWidth = 1; ctx.setLineDash([4, 3]);
    for (const b of boundValues) { ctx.beginPath(); ctx.moveTo(0, Y(b)); ctx.lineTo(w, Y(b)); ctx.stroke(); }
    ctx.setLineDash([]);
    series.forEach((f, k) => {
      ctx.strokeStyle = COLORS.series[k % COLORS.series.length];
      ctx.lineWidth = 1.5;
      ctx.setLineDash(k >= 2 && id === 'strip-wheels' ? [3, 2] : []);
      ctx.beginPath();
      let started = false;
      for (const smp of samples) {
        const v = f(smp.s);
        if (!Number.isFinite(v)) { started = false; continue; }
        if (!started) { ctx.moveTo(X(smp.t_ms), Y(v)); started = true; } else ctx.lineTo(X(smp.t_ms), Y(v));
      }
      ctx.stroke();
    });
    ctx.setLineDash([]);
    if (marks) {
      // Bars from the bottom, up to 40 % of the height for the largest increase in view, so
      // that a steady stream of overruns is a band under the line instead of a wall over it.
      const inc = [];
      let most = 0;
      for (let i = 1; i < samples.length; ++i) {
        const n = marks(samples[i - 1].s, samples[i].s);
        inc.push(n);
        if (n > most) most = n;
      }
      ctx.fillStyle = COLORS.overrun;
      for (let i = 1; i < samples.length; ++i) {
        if (inc[i - 1] > 0) {
          const bar = Math.max(2, 0.4 * h * inc[i - 1] / most);
          ctx.fillRect(X(samples[i].t_ms) - 1, h - bar, 2, bar);
        }
      }
      if (most > 0) ctx.fillText('overruns: up to ' + most + ' per status', w - 170, h - 3);
    }
    ctx.fillStyle = '#333'; ctx.font = '11px sans-serif';
    ctx.fillText(hi.toPrecision(3), 2, 11);
    ctx.fillText(lo.toPrecision(3), 2, h - 3);
  }

  function draw() {
    if (!state.frozen) drawMap();
    drawStrip('strip-errors', [(s) => s.cross_track_m, (s) => s.along_track_m, (s) => s.heading_error_rad]);
    drawStrip('strip-wheels', [(s) => s.command_right_rad_s, (s) => s.command_left_rad_s,
      (s) => s.measured_right_rad_s, (s) => s.measured_left_rad_s],
    (s) => [s.u_min_right_rad_s, s.u_min_left_rad_s, s.u_max_right_rad_s, s.u_max_left_rad_s]);
    drawStrip('strip-timing', [(s) => s.cycle_p99_us], null, (a, b) => Math.max(0, b.overruns - a.overruns));
  }

  // --- the WebSocket to skid-view, reconnected with backoff --------------------------------
  let backoffMs = 500;
  function connect() {
    const url = (location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws';
    let ws;
    try { ws = new WebSocket(url); } catch (e) { retry(); return; }
    ws.onopen = () => { state.socketOpen = true; backoffMs = 500; showLink(); };
    ws.onmessage = (ev) => { if (typeof ev.data === 'string') onMessage(ev.data); };
    ws.onclose = () => {
      if (state.socketOpen) state.socketDownSinceMs = Date.now();
      state.socketOpen = false;
      showLink();
      retry();
    };
    ws.onerror = () => {};  // onclose follows
  }
  function retry() {
    setTimeout(connect, backoffMs);
    backoffMs = Math.min(backoffMs * 2, 5000);
  }

  function freeze(on) {
    state.frozen = Boolean(on);
    $('freeze').textContent = state.frozen ? 'follow' : 'freeze';
    scheduleDraw();
  }
  $('freeze').onclick = () => freeze(!state.frozen);
  // Zooming redraws, so it follows again.
  $('zoom-in').onclick = () => { state.zoom = Math.min(state.zoom * 1.5, 50); freeze(false); };
  $('zoom-out').onclick = () => { state.zoom = Math.max(state.zoom / 1.5, 0.02); freeze(false); };
  map.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    if (state.frozen) freeze(false);
    state.zoom = Math.min(Math.max(state.zoom * (ev.deltaY < 0 ? 1.2 : 1 / 1.2), 0.02), 50);
    scheduleDraw();
  }, { passive: false });
  setInterval(showLink, 1000);  // the "since" counter runs while nothing arrives

  // worldToPixel maps like the map's latest drawing; freeze(true) holds both still.
  window.skidView = { worldToPixel, pixelToWorld, scalePxPerM, freeze, state, colors: COLORS };
  connect();
})();
