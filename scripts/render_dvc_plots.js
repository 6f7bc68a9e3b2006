// Draw every plot of a `dvc plots show` page with the libraries inlined in the page
// itself (no network, no browser): each spec compiled by vega-lite and rendered to SVG by
// vega, beside the page. A plot that cannot be drawn prints FAIL.
//
//     dvc plots show -o /tmp/plots && node scripts/render_dvc_plots.js /tmp/plots/index.html
const fs = require('fs'); const vm = require('vm');
const html = fs.readFileSync(process.argv[2], 'utf8');
const ctx = vm.createContext({console, setTimeout, clearTimeout, setInterval, clearInterval, Promise});
// the page's own inlined scripts, in order (no network: nothing else is loaded)
const scripts = [...html.matchAll(/<script>([\s\S]*?)<\/script>/g)].map(m => m[1]);
for (const s of scripts.slice(0, 2)) vm.runInContext(s, ctx);
const {vega, vegaLite} = ctx;
const re = /var spec = (\{[\s\S]*?\});\s*vegaEmbed\('#([^']+)'/g;
let m, n = 0, ok = 0;
(async () => {
  while ((m = re.exec(html)) !== null) {
    n++;
    try {
      const spec = JSON.parse(m[1]);
      const compiled = vegaLite.compile(spec).spec;
      const view = new vega.View(vega.parse(compiled), {renderer: 'none'});
      const svg = await view.toSVG();
      fs.writeFileSync(require('path').dirname(process.argv[2]) + '/' + m[2] + '.svg', svg);
      ok++; console.log(m[2], svg.length);
    } catch (e) { console.log(m[2], 'FAIL', e.message.slice(0, 200)); }
  }
  console.log(ok + '/' + n);
})();
