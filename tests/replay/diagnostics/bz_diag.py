import csv, math, statistics as st
D='/work/shared/data/routelogs/'
def load(f):
    rows=[]
    with open(D+f) as fh:
        next(fh); r=csv.DictReader(fh)
        for x in r: rows.append({k:(float(v) if v!='' else None) for k,v in x.items()})
    return rows
teach=load('square_lap1_teach.csv')
# map: interpolate bz over odom (teach odom == truth)
td=[r['odom_m'] for r in teach]; tb=[r['bz_gauss'] for r in teach]; ty=[r['theta_y_rad'] for r in teach]
def interp(d, xs, ys):
    if d<=xs[0]: return ys[0]
    if d>=xs[-1]: return ys[-1]
    lo,hi=0,len(xs)-1
    while hi-lo>1:
        m=(lo+hi)//2
        if xs[m]<=d: lo=m
        else: hi=m
    f=(d-xs[lo])/(xs[hi]-xs[lo]) if xs[hi]>xs[lo] else 0
    return ys[lo]+f*(ys[hi]-ys[lo])
def q(v,p):
    v=sorted(v); i=p*(len(v)-1); lo=int(i); hi=min(lo+1,len(v)-1); return v[lo]+(i-lo)*(v[hi]-v[lo])
print('teach bz range %.3f..%.3f, std %.4f G; bz step per 0.1m median %.4f'%(min(tb),max(tb),st.pstdev(tb), q([abs(tb[i+1]-tb[i]) for i in range(len(tb)-1)],0.5)))
for lap in (2,3,4):
    rep=load('square_lap%d_repeat.csv'%lap)
    res=[r['bz_gauss']-interp(r['truth_along_m'],td,tb) for r in rep]
    print('lap%d: bz residual at truth: mean %+.4f std %.4f |res| median %.4f p90 %.4f G'%(lap, st.mean(res), st.pstdev(res), q([abs(x) for x in res],.5), q([abs(x) for x in res],.9)))
    # residual when shifted by +-0.3 m: how distinctive
    for sh in (0.1,0.2,0.3,0.5):
        r2=[r['bz_gauss']-interp(r['truth_along_m']+sh,td,tb) for r in rep]
        print('    shift %+.1f m: |res| median %.4f'%(sh, q([abs(x) for x in r2],.5)))
    # offline matching: per sample, window of +-1 m of repeat travel (truth-scaled? no: odom), find best shift
    errs=[]
    od=[r['odom_m'] for r in rep]; scale=rep[-1]['truth_along_m']/rep[-1]['odom_m']
    for i,r in enumerate(rep):
        # use truth-based local window positions relative to sample i, to see map/measure consistency (oracle of motion)
        idx=[j for j in range(len(rep)) if abs(rep[j]['truth_along_m']-r['truth_along_m'])<=1.0]
        best=None
        for k in range(-60,61):
            sh=k*0.01
            c=sum((rep[j]['bz_gauss']-interp(rep[j]['truth_along_m']+sh,td,tb))**2 for j in idx)
            if best is None or c<best[0]: best=(c,sh)
        errs.append(abs(best[1]))
    print('    oracle-motion 2 m window match |shift| median %.3f p90 %.3f max %.3f'%(q(errs,.5),q(errs,.9),max(errs)))
